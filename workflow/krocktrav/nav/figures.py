"""Navigation figures: per map, one panel per method with the plans (dashed), the
replans made while walking (thin), and the walked tracks (solid, the outcome at their
end) over the minimum-over-headings map on the hillshade; and the reliability diagram of
predicted against achieved success."""

from __future__ import annotations

import numpy as np

from krocktrav.figures import pyplot, save_figure
from krocktrav.files import read_json
from krocktrav.use import oriented_maps
from krocktrav.world.heightmap import Heightmap

COLOURS = {
    "network": "#1f4fd1",
    "network_open": "#6f9bff",
    "straight": "#222222",
    "terrain": "#e07b00",
    "terrain_open": "#f2b366",
    "truth": "#9b2fae",
}
MARKERS = {
    "reached": "*",
    "flipped": "v",
    "left_map": "<",
    "stuck": "X",
    "timeout": "s",
    "gave_up": "P",
}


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
    trial_files: list[str] = (),
) -> None:
    """One panel per method (plan files, their trials' MCAPs and JSONs in the same order)."""
    plt = pyplot()
    from matplotlib.colors import LightSource

    from krocktrav.data.poses import read_mcap

    hm = Heightmap.load(heightmap)
    maps = oriented_maps.load(maps_npy, maps_info)
    xmin, xmax, ymin, ymax = hm.bounds
    sx, sy = hm.size_m
    n = len(plan_files)
    cols = min(n, 3)
    rows = -(-n // cols)
    w = 4.6
    fig, axes = plt.subplots(
        rows, cols, figsize=(w * cols, w * sy / sx * rows + 0.9), dpi=100, squeeze=False
    )
    shade = LightSource(azdeg=315, altdeg=45).hillshade(
        hm.heights, vert_exag=2.0, dx=hm.resolution, dy=hm.resolution
    )
    m = maps.minimum
    d = maps.spacing_m / 2
    ext = (maps.xs[0] - d, maps.xs[-1] + d, maps.ys[0] - d, maps.ys[-1] + d)
    trials_by = [read_json(f)["trials"] for f in trial_files] if trial_files else [[]] * n
    im = None
    for ax, f, mcap, trials in zip(axes.flat, plan_files, trial_mcaps, trials_by, strict=False):
        plans = read_json(f)
        method = plans["method"]
        c = COLOURS.get(method, "k")
        ax.imshow(shade, cmap="gray", origin="lower", extent=(xmin, xmax, ymin, ymax))
        im = ax.imshow(m, cmap="RdYlGn", vmin=0, vmax=1, origin="lower", extent=ext, alpha=0.5)
        unknown = np.where(np.isnan(m), 1.0, np.nan)
        ax.imshow(unknown, cmap="Blues", vmin=0, vmax=1.5, origin="lower", extent=ext, alpha=0.5)
        for pr in plans["pairs"]:
            ax.plot(*pr["start"][:2], "o", color="white", mec="k", ms=5, zorder=5)
            ax.plot(*pr["goal"][:2], "*", color="white", mec="k", ms=9, zorder=5)
            if pr["waypoints"]:
                wp = np.array(pr["waypoints"])
                ok = pr["status"] == "path"
                ax.plot(
                    wp[:, 0], wp[:, 1], "--" if ok else ":", color=c, lw=1.1, alpha=1 if ok else 0.5
                )
        for t in trials:
            for r in t.get("replans") or []:
                if r["path"]:
                    p = np.array(r["path"])
                    ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=0.6, alpha=0.45)
        eps = _episodes(mcap)
        outcome = {t["episode"]: t["outcome"] for t in trials if t.get("episode", -1) >= 0}
        if eps:
            df, meta = read_mcap(mcap)
            for e in meta["episodes"]:
                g = df[df["episode"] == e["episode"]]
                refused = outcome.get(e["episode"]) == "refused"
                ax.plot(g["x"], g["y"], "-", color=c, lw=1.8, alpha=0.35 if refused else 0.95)
                mk = MARKERS.get(e["end_reason"], "o")
                ax.plot(
                    g["x"].iloc[-1],
                    g["y"].iloc[-1],
                    mk,
                    color=c,
                    mec="white",
                    ms=9,
                    alpha=0.4 if refused else 1,
                    zorder=6,
                )
        said_no = sum(t["outcome"] in ("refused", "no_path", "gave_up") for t in trials)
        reached = sum(t["outcome"] == "reached" for t in trials)
        ax.set_title(
            f"{method}: {reached} reached, {said_no} said no, of {len(plans['pairs'])}",
            fontsize=9,
        )
        ax.set_xlim(xmin, xmax)
        ax.set_ylim(ymin, ymax)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    name = maps.info.get("map", "")
    src = maps.info.get("method", "network")
    fig.suptitle(
        f"{name} on the {src} map (min over headings; blue: unknown): plan dashed (dotted: "
        "refused), replans thin, walk solid (faint: a refused plan walked for the record)\n"
        "o start, * goal; track ends: * reached, X stuck, v flipped, < left map, s timeout, "
        "P gave up",
        fontsize=9,
    )
    if im is not None:
        fig.colorbar(im, ax=axes, fraction=0.02, pad=0.01, label="traversability")
    save_figure(fig, out_png)


def reliability_figure(summary_json: str, out_png: str) -> None:
    """Predicted against achieved success over all test maps, per method that predicts;
    marker area ~ walks in the bin; the ECE in the legend."""
    plt = pyplot()

    summary = read_json(summary_json)
    fig, ax = plt.subplots(figsize=(5.2, 5.0), dpi=100)
    ax.plot([0, 1], [0, 1], "-", color="0.6", lw=1)
    for r in summary["rows"]:
        rel = r["reliability"]
        if r["map"] != "all" or not rel["bins"]:
            continue
        x = [b["predicted"] for b in rel["bins"]]
        y = [b["achieved"] for b in rel["bins"]]
        s = [12 + 4 * b["n"] for b in rel["bins"]]
        c = COLOURS.get(r["method"], "k")
        ax.plot(x, y, "-", color=c, lw=1)
        ax.scatter(
            x,
            y,
            s=s,
            color=c,
            alpha=0.8,
            label=f"{r['method']} (ECE {rel['ece']:.3f}, {rel['n']} walks)",
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xlabel("predicted success of the plan")
    ax.set_ylabel("achieved (share of walks that reached the goal)")
    ax.set_title(
        "Predicted against achieved success, test maps\n(10 bins; area ~ walks)", fontsize=9
    )
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save_figure(fig, out_png)
