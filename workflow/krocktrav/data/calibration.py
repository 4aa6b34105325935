"""Flat-ground calibration: what the robot's gait is like before any terrain gets in the way.

Measured once per study, on the calibration map's logs and by driving the model:

- the stride period, which the patch heading averages over (`heading_window_s`);
- the end of the gait's ramp-in (`steady_start_s`): windows start only after it;
- how far Krock walks per window on flat ground (steady windows only): the patch reach
  and the default label threshold come from it;
- the whole body's footprint over a gait cycle (every link's collision shape): how far
  the patch reaches behind the pose and to the sides.

See docs/patches.md.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.data.advancement import advancement, clean, heading
from krocktrav.data.calibration_file import load_calibration as load_calibration  # re-export
from krocktrav.errors import DataError
from krocktrav.files import read_parquet, write_json
from krocktrav.world.heightmap import Heightmap

CALIBRATION_WINDOWS_S = (1.0, 2.0, 3.0)
# The steady per-stride speed is the median over strides starting this many strides after
# the walk starts (the ramp-in takes one).
_STEADY_AFTER_STRIDES = 2.0


def steady_start(df: pd.DataFrame, stride_s: float, walk_start_s: float, tolerance: float) -> dict:
    """When the gait is steady on flat ground: the earliest t after which the speed over
    every stride starting at t or later stays within `tolerance` x the steady speed, in
    every episode (the latest of the episodes' times).

    Per-stride speed: advancement over one stride (projected on the stride-averaged
    heading) / stride; steady speed: its median over strides starting
    `_STEADY_AFTER_STRIDES` strides after the walk starts.
    """
    df = df.reset_index(drop=True).assign(heading=heading(df, stride_s))
    t = df["t"].to_numpy()
    # One stride, rounded to whole pose periods so that t + stride is a logged time.
    period = float(np.median(np.diff(np.sort(np.unique(t)))))
    stride_w = max(1, round(stride_s / period)) * period
    v = advancement(df, stride_w, heading_col="heading") / stride_w
    late = np.isfinite(v) & (t >= walk_start_s + _STEADY_AFTER_STRIDES * stride_s)
    if not late.any():
        raise DataError(
            f"calibration: episodes of {t.max():.2f} s are too short to measure the steady "
            f"gait (need the walk start {walk_start_s} s + {_STEADY_AFTER_STRIDES + 1:g} "
            f"strides of {stride_s} s)"
        )
    v_steady = float(np.median(v[late]))
    off = np.isfinite(v) & (np.abs(v - v_steady) > tolerance * v_steady) & (t >= walk_start_s)
    # Per episode: the first logged time after its last off-tolerance stride start.
    keys = ["map", "seed", "episode"]
    # An episode cut short at the map's edge is censored: it may end before it is steady.
    edge = (
        df["end_reason"].astype(str).eq("edge").to_numpy()
        if "end_reason" in df.columns
        else np.zeros(len(df), bool)
    )
    frame = df[keys].assign(t=t, off=off, valid=np.isfinite(v), edge=edge)
    starts = []
    for _, g in frame.groupby(keys, observed=True, sort=True):
        censored = bool(g["edge"].any())
        g = g[g["valid"] & (g["t"] >= walk_start_s)]
        if g.empty:
            continue
        bad = g["t"][g["off"]]
        later = g["t"][g["t"] > bad.max()] if len(bad) else g["t"]
        if later.empty and censored:
            continue
        if later.empty:
            raise DataError(
                f"calibration: episode {tuple(g.iloc[0][keys])} never reaches a steady gait "
                f"(per-stride speed within {tolerance:.0%} of {v_steady:.3f} m/s)"
            )
        starts.append(float(later.min()))
    if not starts:
        raise DataError(
            "calibration: every flat-ground episode ended at the map's edge before its gait "
            "was steady: use a larger calibration map or a shorter spawn margin"
        )
    return {
        "steady_start_s": float(max(starts)),
        "steady_start_median_s": float(np.median(starts)),
        "steady_speed_m_s": v_steady,
        "tolerance": tolerance,
        "episodes": len(starts),
    }


def calibrate(
    cfg: dict,
    logs_parquets: list[str],
    heightmap_path: str,
    out_json: str,
    footprint: dict | None = None,
) -> dict:
    """Stride, steady start, flat-ground advancement per window and the body's footprint.

    `footprint` overrides the one measured by driving the model (tests)."""
    if footprint is None:
        from krocktrav.sim.body import gait_footprint

        footprint = gait_footprint(cfg["robot"]["urdf"], cfg["robot"]["gait"])
    df = pd.concat([read_parquet(p) for p in logs_parquets], ignore_index=True)
    if df.empty:
        raise DataError(f"calibration logs {logs_parquets} have no rows")
    cleaning = cfg["cleaning"]
    stride_s = float(footprint["stride_s"])
    steady = steady_start(df, stride_s, cleaning["drop_first_s"], cleaning["steady_tolerance"])
    bounds = Heightmap.load(heightmap_path, mmap=True).bounds
    window = cfg["advancement"]["window_s"]
    result = {
        "map": ",".join(sorted(df["map"].astype(str).unique())),
        "window_s": window,
        "heading_window_s": stride_s,
        "steady_start_s": steady["steady_start_s"],
        "steady": steady,
        "footprint": footprint,
        "windows": {},
    }
    for w in sorted({*CALIBRATION_WINDOWS_S, window}):
        cleaned, _ = clean(df, bounds, cleaning, w, steady["steady_start_s"], stride_s)
        adv = cleaned["advancement"].to_numpy()
        if len(adv) == 0:
            raise DataError(f"calibration: no clean samples for a {w} s window in {logs_parquets}")
        result["windows"][f"{w:g}"] = {
            "mean_m": float(adv.mean()),
            "std_m": float(adv.std()),
            "p99_m": float(np.percentile(adv, 99)),
            "samples": int(len(adv)),
        }
    chosen = result["windows"][f"{window:g}"]
    result["mean_advancement_m"] = chosen["mean_m"]
    # A robust maximum: the patch must reach as far as the robot can go in one window.
    result["max_advancement_m"] = chosen["p99_m"]
    result["speed_m_s"] = chosen["mean_m"] / window
    write_json(out_json, result)
    return result
