"""Figures of the campaign: robot paths over each map's hillshade."""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.errors import DataError
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import read_parquet
from krocktrav.world.heightmap import Heightmap


def draw_maps(
    maps: list[str],
    heightmap_paths: list[str],
    advancement_parquets: list[str],
    out_pngs: list[str],
    window_s: float | None = None,
) -> None:
    """`trajectories` of several maps in one process: the i-th map's heights and picture
    are the i-th of each list; each advancement table goes to the map its `map` column
    names."""
    if not len(maps) == len(heightmap_paths) == len(out_pngs):
        raise DataError(
            f"trajectories: {len(maps)} maps, {len(heightmap_paths)} heightmaps and "
            f"{len(out_pngs)} pictures: expected one of each per map"
        )
    by_map: dict[str, list[pd.DataFrame]] = {m: [] for m in maps}
    for p in advancement_parquets:
        df = read_parquet(p)
        names = df["map"].astype(str)
        unknown = sorted(set(names) - set(by_map))
        if unknown:
            raise DataError(f"{p}: holds map(s) {unknown}, none of {sorted(by_map)}")
        for name, part in df.groupby(names):
            by_map[name].append(part)
    for m, h, out in zip(maps, heightmap_paths, out_pngs, strict=True):
        trajectories(h, by_map[m], out, window_s)


def trajectories(
    heightmap_path: str,
    frames: list[pd.DataFrame],
    out_png: str,
    window_s: float | None = None,
) -> None:
    """Every cleaned path of one map (its advancement tables) over its hillshade, coloured
    by advancement."""
    plt = pyplot()

    from krocktrav.world.preview import hillshade

    hm = Heightmap.load(heightmap_path)
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    xmin, xmax, ymin, ymax = hm.bounds
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    fig, ax = plt.subplots(figsize=(6.5, 6.5 * aspect + 0.6))
    # hillshade() puts +y up (row 0 = max y), matching origin="upper" with this extent.
    ax.imshow(hillshade(hm), cmap="gray", extent=(xmin, xmax, ymin, ymax), origin="upper")
    if not df.empty:
        lim = max(0.05, float(np.nanpercentile(np.abs(df["advancement"]), 99)))
        sc = None
        for _, run in df.groupby(["seed", "episode"], observed=True):
            sc = ax.scatter(
                run["x"],
                run["y"],
                c=run["advancement"],
                s=1.5,
                cmap="RdYlGn",
                vmin=-lim,
                vmax=lim,
                linewidths=0,
            )
        label = "advancement (m)" + (f" over {window_s:g} s" if window_s else "")
        fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
    name = hm.meta.get("spec", heightmap_path)
    ax.set(
        xlabel="x (m)",
        ylabel="y (m)",
        xlim=(xmin, xmax),
        ylim=(ymin, ymax),
        title=f"{len(df.groupby(['seed', 'episode'], observed=True)) if len(df) else 0} runs"
        f" on {name}",
    )
    ax.title.set_fontsize(8)
    fig.tight_layout()
    save_figure(fig, out_png, dpi=110)
