"""Figure of one map's plans: planned paths (dashed) and walked tracks (solid, with the
outcome at their end) of every method over the minimum-over-headings traversability map
laid on the hillshade."""

from __future__ import annotations

import numpy as np

from krocktrav.io import atomic_path, read_json
from krocktrav.use.plan import load_oriented_maps
from krocktrav.world.heightmap import Heightmap

COLOURS = {"network": "#1f4fd1", "straight": "#222222", "terrain": "#e07b00", "truth": "#9b2fae"}
MARKERS = {"reached": "*", "flipped": "v", "left_map": "<", "stuck": "X", "timeout": "s"}


def _episodes(mcap_path: str) -> list:
    """The `episodes` metadata record of a trials MCAP (without reading its messages)."""
    import json

    from mcap.reader import make_reader

    from krocktrav.data.poses import LogError

    try:
        with open(mcap_path, "rb") as f:
            for m in make_reader(f).iter_metadata():
                if m.name == "episodes":
                    return json.loads(m.metadata["json"])
    except Exception as e:  # the mcap reader raises many types on corrupt data
        raise LogError(f"{mcap_path}: not a readable MCAP file ({type(e).__name__}: {e})") from e
    return []


def paths_figure(
    heightmap: str,
    maps_npy: str,
    maps_info: str,
    plan_files: list[str],
    trial_mcaps: list[str],
    out_png: str,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LightSource

    from krocktrav.data.poses import read_mcap

    hm = Heightmap.load(heightmap)
    maps = load_oriented_maps(maps_npy, maps_info)
    xmin, xmax, ymin, ymax = hm.bounds
    sx, sy = hm.size_m
    fig, ax = plt.subplots(figsize=(7.5, 7.5 * sy / sx + 0.6), dpi=110)
    shade = LightSource(azdeg=315, altdeg=45).hillshade(
        hm.heights, vert_exag=2.0, dx=hm.resolution, dy=hm.resolution
    )
    ax.imshow(shade, cmap="gray", origin="lower", extent=(xmin, xmax, ymin, ymax), vmin=0, vmax=1)
    m = maps.minimum
    d = maps.spacing_m / 2
    ext = (maps.xs[0] - d, maps.xs[-1] + d, maps.ys[0] - d, maps.ys[-1] + d)
    im = ax.imshow(m, cmap="RdYlGn", vmin=0, vmax=1, origin="lower", extent=ext, alpha=0.55)
    unknown = np.where(np.isnan(m), 1.0, np.nan)
    ax.imshow(unknown, cmap="Blues", vmin=0, vmax=1.5, origin="lower", extent=ext, alpha=0.5)
    fig.colorbar(im, ax=ax, fraction=0.04, pad=0.02, label="min over headings (blue: unknown)")
    for f in plan_files:
        plans = read_json(f)
        c = COLOURS.get(plans["method"], "k")
        for i, pr in enumerate(plans["pairs"]):
            sxy, gxy = pr["start"], pr["goal"]
            ax.plot(*sxy[:2], "o", color="white", mec="k", ms=7, zorder=5)
            ax.plot(*gxy[:2], "*", color="white", mec="k", ms=12, zorder=5)
            if pr["status"] == "path":
                w = np.array(pr["waypoints"])
                ax.plot(
                    w[:, 0],
                    w[:, 1],
                    "--",
                    color=c,
                    lw=1.4,
                    label=plans["method"] if i == 0 else None,
                )
            else:
                ax.plot(
                    [], [], "--", color=c, label=f"{plans['method']} (no path)" if i == 0 else None
                )
    for f in trial_mcaps:
        if not _episodes(f):  # no pair had a path: nothing was walked
            continue
        df, meta = read_mcap(f)
        c = COLOURS.get(meta["job"].get("method"), "k")
        for e in meta["episodes"]:
            g = df[df["episode"] == e["episode"]]
            ax.plot(g["x"], g["y"], "-", color=c, lw=2.0, alpha=0.9)
            mk = MARKERS.get(e["end_reason"], "o")
            ax.plot(g["x"].iloc[-1], g["y"].iloc[-1], mk, color=c, mec="white", ms=11, zorder=6)
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    name = maps.info.get("map", "")
    src = maps.info.get("method", "network")
    ax.set_title(
        f"{name}: planned (dashed) and walked (solid) paths on the {src} map\n"
        "o start, * goal; track ends: * reached, X stuck, v flipped, < left map, s timeout",
        fontsize=9,
    )
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
