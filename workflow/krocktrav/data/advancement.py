"""Cleaning and advancement of pose logs, and the flat-ground calibration.

Advancement at time t over a window w (simulated seconds) is the displacement from t to
t + w projected on the robot's heading at t: positive forward, negative backward.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.errors import DataError
from krocktrav.io import read_json, read_parquet, write_json, write_parquet
from krocktrav.world.heightmap import Heightmap

DROP_REASONS = ("settle", "flipped", "edge", "window_past_end")


def advancement(df: pd.DataFrame, window_s: float, rate_hz: float | None = None) -> np.ndarray:
    """Signed advancement per row over `window_s`, NaN where t + window is not logged.

    Rows are grouped by (map, seed, episode) where those columns exist; within an episode
    the future pose is found by simulated time, not by row count.
    """
    keys = [k for k in ("map", "seed", "episode") if k in df.columns]
    # One integer run id per episode; poses sorted by (run, t).
    run = (
        df.groupby(keys, sort=False, observed=True).ngroup().to_numpy()
        if keys
        else np.zeros(len(df), np.int64)
    )
    t = df["t"].to_numpy()
    order = np.lexsort((t, run))
    run_s, t_s = run[order], t[order]
    # Match t + w within half a sample period of the log's rate.
    if rate_hz is None:
        steps = np.diff(t_s)[np.diff(run_s) == 0]
        rate_hz = 1.0 / np.median(steps) if len(steps) else 1.0
    tol = 0.5 / rate_hz
    # Searching on (run, t) as one key: offset each run far apart on the time axis.
    span = (t_s.max() - t_s.min() + window_s + 1.0) if len(t_s) else 1.0
    key = run_s * span + t_s
    j = np.searchsorted(key, key + window_s - tol)
    j_ok = j < len(key)
    j = np.minimum(j, len(key) - 1)
    ok = j_ok & (run_s[j] == run_s) & (np.abs(t_s[j] - (t_s + window_s)) <= tol)
    x, y, yaw = (df[c].to_numpy()[order] for c in ("x", "y", "yaw"))
    adv_s = (x[j] - x) * np.cos(yaw) + (y[j] - y) * np.sin(yaw)
    adv_s[~ok] = np.nan
    out = np.empty(len(df))
    out[order] = adv_s
    return out


def clean(
    df: pd.DataFrame, hm_bounds: tuple[float, float, float, float], cleaning: dict, window_s: float
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Advancement plus the rows that survive cleaning, and per episode the rows dropped
    for each reason.

    Reasons, in the order applied: the settle period at each episode start; flipped poses;
    everything from the first time the robot comes within the edge margin; rows whose
    window reaches past the end of the episode.
    """
    df = df.copy()
    df["advancement"] = advancement(df, window_s)
    xmin, xmax, ymin, ymax = hm_bounds
    x, y = df["x"].to_numpy(), df["y"].to_numpy()
    edge_d = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
    keys = [k for k in ("map", "seed", "episode") if k in df.columns]
    groups = [df[k] for k in keys]
    near = pd.Series(edge_d < cleaning["edge_margin_m"], index=df.index)
    after_edge = near.groupby(groups, observed=True).cummax().to_numpy()
    masks = {
        "settle": df["t"].to_numpy() < cleaning["drop_first_s"],
        "flipped": (np.abs(df["roll"].to_numpy()) > cleaning["max_tilt_rad"])
        | (np.abs(df["pitch"].to_numpy()) > cleaning["max_tilt_rad"]),
        "edge": after_edge,
        "window_past_end": np.isnan(df["advancement"].to_numpy()),
    }
    keep = np.ones(len(df), bool)
    counts = {"rows_in": keep.copy()}
    for reason in DROP_REASONS:
        counts[reason] = keep & masks[reason]
        keep &= ~masks[reason]
    counts["rows_out"] = keep
    per_episode = (
        pd.DataFrame(counts).astype(np.int64).groupby(groups, observed=True).sum().reset_index()
    )
    return df[keep].reset_index(drop=True), per_episode


def totals(per_episode: pd.DataFrame) -> dict[str, int]:
    return {k: int(per_episode[k].sum()) for k in ("rows_in", *DROP_REASONS, "rows_out")}


def run(cfg: dict, logs_parquet: str, heightmap_path: str, out_parquet: str, drops_json: str):
    df = read_parquet(logs_parquet)
    if df.empty:
        raise DataError(f"{logs_parquet}: log has no rows")
    hm = Heightmap.load(heightmap_path, mmap=True)
    cleaned, per_episode = clean(df, hm.bounds, cfg["cleaning"], cfg["advancement"]["window_s"])
    # Keep what downstream stages need; joints stay in the log Parquet.
    cols = ["map", "seed", "episode", "t", "x", "y", "z", "roll", "pitch", "yaw", "advancement"]
    write_parquet(out_parquet, cleaned[cols])
    write_json(
        drops_json,
        {
            "window_s": cfg["advancement"]["window_s"],
            **totals(per_episode),
            "episodes": per_episode.astype({"map": str}).to_dict("records"),
        },
    )


def summarise_drops(drops_jsons: list[str], out_csv: str) -> pd.DataFrame:
    """One row per run (map, seed, episode): rows in, dropped per reason, rows out."""
    from krocktrav.io import atomic_path

    rows = [r for p in drops_jsons for r in read_json(p)["episodes"]]
    table = pd.DataFrame(
        rows, columns=["map", "seed", "episode", "rows_in", *DROP_REASONS, "rows_out"]
    )
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    return table
