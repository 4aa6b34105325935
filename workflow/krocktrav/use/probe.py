"""The simulator against the network on hand-made terrain (docs/explain.md).

A probe map (family `probe`) lays out cells, each a lane with one obstacle (a wall of
height h at distance d, a step, a ramp, a trench) ahead of a known start pose. The
simulator walks every cell in several seeded episodes, like any map (`spawn` 'cells').
Per cell this compares:

- the network: the model's calibrated probability for the patch cut at the cell's start
  pose and heading (and, as a check, its mean over the patches at the poses where the
  episodes' windows actually start);
- the simulator: the share of the cell's episodes whose advancement over the study's
  window, from the steady start, exceeds the study's threshold. An episode that flips
  before its window ends is a failure; one that leaves the map is censored (left out).

They agree on a cell when both say traversable (p >= 0.5, a majority of episodes) or
both say not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.data.advancement import advancement
from krocktrav.data.patches import PatchGeometry, cut, threshold_m
from krocktrav.errors import DataError
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import atomic_path, read_parquet, write_json, write_parquet
from krocktrav.sim.robot import tilt
from krocktrav.world.heightmap import Heightmap

CELL_COLUMNS = [
    "map",
    "obstacle",
    "cell",
    "row",
    "col",
    "magnitude",
    "unit",
    "distance_m",
    "p_network",
    "p_network_actual",
    "episodes",
    "successes",
    "flips",
    "censored",
    "sim_share",
    "advancement_mean_m",
    "start_offset_m",
    "network_traversable",
    "sim_traversable",
    "agree",
]


# The gait's ramp-in: its first stride, 1 / sim.robot.STRIDE_HZ (a test checks they agree;
# not imported, so that this stage does not depend on the simulator's code).
RAMP_IN_S = 1.25


def window_start_s(cleaning: dict, calibration: dict) -> float:
    """When a probe episode's window starts: the calibration's steady start where it has
    one, else the settle period plus the gait's ramp-in."""
    if "steady_start_s" in calibration:
        return float(calibration["steady_start_s"])
    return float(cleaning["drop_first_s"]) + RAMP_IN_S


def _tilt(df: pd.DataFrame) -> np.ndarray:
    """Angle (rad) between the body's up axis and world z (the simulator's flip test)."""
    return tilt(df[["qx", "qy", "qz", "qw"]].to_numpy(np.float64))


def episode_outcomes(
    poses: pd.DataFrame,
    hm: Heightmap,
    t0: float,
    window_s: float,
    threshold: float,
    max_tilt_rad: float,
    edge_margin_m: float,
) -> pd.DataFrame:
    """One row per (seed, episode) of a probe map: its cell, the pose where its window
    starts (t0), the advancement over the window and the outcome, one of 'success',
    'short' (advanced no more than the threshold), 'flipped' (a failure: the episode ended
    in a flip before the window's end) or 'censored' (it left the map)."""
    cells = hm.meta.get("cells")
    if not cells:
        raise DataError(f"{hm.meta.get('spec', 'map')}: not a probe map (its sidecar has no cells)")
    keys = ["seed", "episode"]
    df = poses.sort_values([*keys, "t"]).reset_index(drop=True)
    per_seed = df.groupby("seed")["episode"].nunique()
    bad = per_seed[per_seed != len(cells)]
    if len(bad):
        raise DataError(
            f"probe map {hm.meta.get('spec', '')}: seeds {bad.to_dict()} logged that many "
            f"episodes, the map has {len(cells)} cells (one episode per cell and seed; rerun "
            "its simulation)"
        )
    df["advancement"] = advancement(df, window_s)
    g = df.groupby(keys, sort=True)
    last = g.tail(1).set_index(keys)
    # The row at t0 (within half a pose period): where the window starts.
    period = float(np.median(np.diff(np.unique(df["t"].to_numpy()))))
    at = df[np.abs(df["t"].to_numpy() - t0) <= period / 2 + 1e-9]
    at = at.drop_duplicates(keys).set_index(keys)
    out = pd.DataFrame(index=last.index)
    out["cell"] = out.index.get_level_values("episode").to_numpy()
    for c in ("x", "y", "yaw", "advancement"):
        out[c] = at[c].reindex(out.index)
    if "end_reason" in last.columns:  # the pose tables of a simulator that records it
        reason = last["end_reason"].astype(str).to_numpy()
    else:  # the simulator's own tests, on its last logged pose
        flipped = _tilt(last) > max_tilt_rad
        near = hm.distance_to_edge(last["x"].to_numpy(), last["y"].to_numpy()) < edge_margin_m
        reason = np.where(flipped, "flipped", np.where(near, "edge", "time"))
    ended = np.isnan(out["advancement"].to_numpy())
    if (ended & (reason == "time")).any():
        e = out.index[ended & (reason == "time")][0]
        raise DataError(
            f"probe episode (seed, episode) {e} ends at {last.loc[e, 't']:.2f} s, before its "
            f"window {t0:.2f} + {window_s:g} s ends: raise probe.episode_s"
        )
    adv = out["advancement"].to_numpy()
    out["outcome"] = np.where(
        ~ended,
        np.where(adv > threshold, "success", "short"),
        np.where(reason == "flipped", "flipped", "censored"),
    )
    return out.reset_index()


def _geometry(geometry: dict, source: str) -> PatchGeometry:
    missing = [k for k in ("pixels", "resolution_m", "behind_m", "ahead_m") if k not in geometry]
    if missing:
        raise DataError(f"{source}: the model file has no patch geometry {missing} (retrain it)")
    g = geometry
    return PatchGeometry(
        float(g["resolution_m"]), float(g["behind_m"]), float(g["ahead_m"]), int(g["pixels"])
    )


def compare(
    hm: Heightmap, episodes: pd.DataFrame, model, model_source: str, map_name: str
) -> pd.DataFrame:
    """The per-cell table (CELL_COLUMNS): network against simulator."""
    geo = _geometry(model.geometry, model_source)
    probe, cells = hm.meta["probe"], pd.DataFrame(hm.meta["cells"])
    patches, _ = cut(hm, cells["x"], cells["y"], cells["yaw"], geo)
    p_start = model.predict(patches)
    # The same model at the poses where each episode's window really began.
    has = episodes["x"].notna().to_numpy()
    p_actual = np.full(len(episodes), np.nan)
    if has.any():
        e = episodes[has]
        p_actual[has] = model.predict(cut(hm, e["x"], e["y"], e["yaw"], geo)[0])
    start = cells.set_index("cell").loc[episodes["cell"]]
    ep = episodes.assign(
        p_actual=p_actual,
        offset=(episodes["x"].to_numpy() - start["x"].to_numpy()) * np.cos(start["yaw"].to_numpy())
        + (episodes["y"].to_numpy() - start["y"].to_numpy()) * np.sin(start["yaw"].to_numpy()),
        success=episodes["outcome"] == "success",
        flip=episodes["outcome"] == "flipped",
        censored=episodes["outcome"] == "censored",
        adv_ok=episodes["advancement"].where(episodes["outcome"].isin(["success", "short"])),
    )
    agg = ep.groupby("cell").agg(
        p_network_actual=("p_actual", "mean"),
        episodes=("outcome", "size"),
        successes=("success", "sum"),
        flips=("flip", "sum"),
        censored=("censored", "sum"),
        advancement_mean_m=("adv_ok", "mean"),
        start_offset_m=("offset", "mean"),
    )
    t = cells[["cell", "row", "col", "magnitude", "distance_m"]].join(agg, on="cell")
    judged = t["episodes"] - t["censored"]
    t["sim_share"] = np.where(judged > 0, t["successes"] / judged.where(judged > 0, 1), np.nan)
    t["p_network"] = p_start.astype(np.float64)
    t["network_traversable"] = t["p_network"] >= 0.5
    # A majority of the cell's judged episodes (a tie is not a majority).
    t["sim_traversable"] = t["sim_share"] > 0.5
    t["agree"] = (t["network_traversable"] == t["sim_traversable"]) & (judged > 0)
    t["map"], t["obstacle"], t["unit"] = map_name, probe["obstacle"], probe["unit"]
    return t[CELL_COLUMNS].reset_index(drop=True)


def run(
    cfg: dict,
    heightmap_path: str,
    poses_parquets: list[str],
    calibration_path: str,
    model_path: str,
    out_parquet: str,
    figure_png: str,
) -> pd.DataFrame:
    """Compare the model and the simulator on every cell of one probe map."""
    from krocktrav.data.calibration_file import load_calibration
    from krocktrav.learn import predictor

    hm = Heightmap.load(heightmap_path)
    name = Path(heightmap_path).stem
    cal = load_calibration(calibration_path)
    poses = pd.concat([read_parquet(p) for p in poses_parquets], ignore_index=True)
    if poses.empty:
        raise DataError(f"probe map {name}: pose tables {poses_parquets} have no rows")
    t0 = window_start_s(cfg["cleaning"], cal)
    window = cfg["advancement"]["window_s"]
    thr = threshold_m(cfg["patches"], cal)
    eps = episode_outcomes(
        poses,
        hm,
        t0,
        window,
        thr,
        cfg["cleaning"]["max_tilt_rad"],
        cfg["cleaning"]["edge_margin_m"],
    )
    model = predictor.load(model_path)
    table = compare(hm, eps, model, model_path, name)
    write_parquet(out_parquet, table)
    _map_figure(hm, table, figure_png, name, t0, window, thr)
    print(
        f"probe {name}: {len(table)} cells x {int(table['episodes'].max())} episodes; window "
        f"{t0:.2f} + {window:g} s, threshold {thr:.3f} m; agree on {int(table['agree'].sum())}"
        f" of {len(table)} cells; mean start offset {table['start_offset_m'].mean():+.3f} m",
    )
    return table


# --------------------------------------------------------------------------- figures


def _label(obstacle: str, unit: str) -> str:
    return {
        "wall": "wall height",
        "step_up": "step-up height",
        "step_down": "step-down height",
        "ramp": "ramp slope",
        "trench": "trench width",
    }.get(obstacle, "magnitude") + f" ({unit})"


def _heat(
    ax,
    grid: np.ndarray,
    t: pd.DataFrame,
    cmap: str,
    vmin: float,
    vmax: float,
    title: str,
    boxes: bool = False,
):
    rows = sorted(t["distance_m"].unique())
    cols = sorted(t["magnitude"].unique())
    im = ax.imshow(grid, cmap=cmap, vmin=vmin, vmax=vmax, origin="lower", aspect="auto")
    for (r, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(c, r, f"{v:.2f}", ha="center", va="center", fontsize=6)
    for _, cell in t[~t["agree"] & boxes].iterrows():  # disagreeing cells boxed
        ax.add_patch(
            pyplot().Rectangle(
                (cell["col"] - 0.5, cell["row"] - 0.5), 1, 1, fill=False, ec="k", lw=1.5
            )
        )
    fmt = "{:.2f}" if t["unit"].iloc[0] == "m" else "{:.0f}"
    ax.set_xticks(range(len(cols)), [fmt.format(v) for v in cols], fontsize=7)
    ax.set_yticks(range(len(rows)), [f"{v:.2f}" for v in rows], fontsize=7)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(_label(t["obstacle"].iloc[0], t["unit"].iloc[0]), fontsize=8)
    ax.set_ylabel("distance ahead (m)", fontsize=8)
    return im


def _grid(t: pd.DataFrame, col: str) -> np.ndarray:
    g = np.full((t["row"].max() + 1, t["col"].max() + 1), np.nan)
    g[t["row"].to_numpy(), t["col"].to_numpy()] = t[col].to_numpy(np.float64)
    return g


def _map_figure(
    hm: Heightmap, t: pd.DataFrame, path: str, name: str, t0: float, window: float, thr: float
) -> None:
    from krocktrav.world.preview import preview_image

    plt = pyplot()
    rows = int(t["row"].max()) + 1
    h = 1.2 + 0.45 * rows
    fig = plt.figure(figsize=(15, 2.6 + h), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[2.4, h])
    ax = top.subplots()
    xmin, xmax, ymin, ymax = hm.bounds
    ax.imshow(preview_image(hm), extent=(xmin, xmax, ymin, ymax), origin="upper")
    cells = pd.DataFrame(hm.meta["cells"])
    u, v = 0.4 * np.cos(cells["yaw"]), 0.4 * np.sin(cells["yaw"])  # 0.4 m arrows
    ax.quiver(cells["x"], cells["y"], u, v, color="r", angles="xy", scale_units="xy", scale=1)
    ax.plot(cells["spawn_x"], cells["spawn_y"], "w.", ms=3)
    ax.set(xlabel="x (m)", ylabel="y (m)")
    ax.set_title(
        f"{name}: {len(cells)} cells; arrows: start poses (heading), dots: spawns", fontsize=9
    )
    axes = bottom.subplots(1, 3)
    diff = _grid(t, "p_network") - _grid(t, "sim_share")
    im0 = _heat(axes[0], _grid(t, "p_network"), t, "RdYlGn", 0, 1, "network: P(traversable)")
    _heat(axes[1], _grid(t, "sim_share"), t, "RdYlGn", 0, 1, "simulator: share of episodes")
    im2 = _heat(axes[2], diff, t, "coolwarm", -1, 1, "network - simulator (boxed: disagree)", True)
    bottom.colorbar(im0, ax=axes[:2], shrink=0.9, label="traversable")
    bottom.colorbar(im2, ax=axes[2], shrink=0.9)
    bottom.suptitle(
        f"window {t0:.2f}-{t0 + window:.2f} s, traversable iff advancement > {thr:.3f} m "
        f"(flips fail); agree on {int(t['agree'].sum())} of {len(t)} cells",
        fontsize=9,
    )
    save_figure(fig, path, dpi=100)


# --------------------------------------------------------------------------- agreement


def agreement(cell_parquets: list[str], out_json: str, out_csv: str, figure_png: str) -> dict:
    """Agreement over every probe cell: the share per map and overall, the disagreeing
    cells as a table, and one figure."""
    t = pd.concat([read_parquet(p) for p in cell_parquets], ignore_index=True)
    if t.empty:
        raise DataError(f"probe agreement: no cells in {cell_parquets}")
    per_map = {
        m: {
            "obstacle": str(g["obstacle"].iloc[0]),
            "cells": int(len(g)),
            "agree": int(g["agree"].sum()),
            "share": float(g["agree"].mean()),
            "agree_at_actual_poses": float(
                ((g["p_network_actual"] >= 0.5) == g["sim_traversable"]).mean()
            ),
        }
        for m, g in t.groupby("map", sort=True)
    }
    summary = {
        "cells": int(len(t)),
        "agree": int(t["agree"].sum()),
        "share": float(t["agree"].mean()),
        "episodes": int(t["episodes"].sum()),
        "flips": int(t["flips"].sum()),
        "censored": int(t["censored"].sum()),
        "network_traversable": int(t["network_traversable"].sum()),
        "sim_traversable": int(t["sim_traversable"].sum()),
        "maps": per_map,
    }
    dis = t[~t["agree"]].copy()
    dis["difference"] = dis["p_network"] - dis["sim_share"]
    cols = ["map", "obstacle", "magnitude", "unit", "distance_m", "p_network", "sim_share"]
    cols += ["episodes", "flips", "difference"]
    dis = dis.sort_values(["map", "row", "col"])[cols]
    with atomic_path(out_csv) as tmp:
        dis.to_csv(tmp, index=False, float_format="%.3f")
    _agreement_figure(t, summary, dis, figure_png)
    write_json(out_json, summary)
    return summary


def _agreement_figure(t: pd.DataFrame, summary: dict, dis: pd.DataFrame, path: str) -> None:
    plt = pyplot()
    listed = dis.reindex(dis["difference"].abs().sort_values(ascending=False).index)[:18]
    fig = plt.figure(figsize=(13, 4.2 + 0.2 * len(listed)), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=[4.0, 0.6 + 0.2 * len(listed)])
    a0, a1 = top.subplots(1, 2, width_ratios=[1, 1.3])
    maps = list(summary["maps"])
    share = [summary["maps"][m]["share"] for m in maps]
    a0.barh(maps, share, color="tab:green")
    for i, m in enumerate(maps):
        s = summary["maps"][m]
        a0.text(s["share"] + 0.01, i, f"{s['agree']}/{s['cells']}", va="center", fontsize=8)
    a0.axvline(summary["share"], color="k", ls="--", lw=1)
    a0.set(xlim=(0, 1.15), xlabel="share of cells where network and simulator agree")
    a0.set_title(
        f"agree on {summary['agree']} of {summary['cells']} cells ({summary['share']:.0%})",
        fontsize=9,
    )
    a0.invert_yaxis()
    for m, g in t.groupby("map", sort=True):
        a1.scatter(g["sim_share"], g["p_network"], s=18, label=m, alpha=0.8)
    a1.axhline(0.5, color="k", lw=0.8)
    a1.axvline(0.5, color="k", lw=0.8)
    a1.set(
        xlim=(-0.05, 1.05),
        ylim=(-0.05, 1.05),
        xlabel="simulator: share of episodes traversable",
        ylabel="network: P(traversable) at the start pose",
    )
    a1.set_title("each cell (top-left, bottom-right: disagreement)", fontsize=9)
    a1.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    ax = bottom.subplots()
    ax.axis("off")
    if len(listed):
        rows = [
            [
                r["map"],
                f"{r['magnitude']:g} {r['unit']}",
                f"{r['distance_m']:.2f}",
                f"{r['p_network']:.2f}",
                f"{r['sim_share']:.2f} ({r['episodes']}, {r['flips']} flips)",
            ]
            for _, r in listed.iterrows()
        ]
        tab = ax.table(
            rows,
            colLabels=["map", "magnitude", "distance (m)", "network p", "simulator (episodes)"],
            loc="upper center",
            cellLoc="left",
        )
        tab.auto_set_font_size(False)
        tab.set_fontsize(7)
        more = f" (the {len(listed)} largest of {len(dis)})" if len(dis) > len(listed) else ""
        ax.set_title(f"cells where they disagree{more}", fontsize=9)
    else:
        ax.set_title("they agree on every cell", fontsize=9)
    save_figure(fig, path, dpi=100)
