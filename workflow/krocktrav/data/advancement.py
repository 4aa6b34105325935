"""Cleaning and advancement of pose logs: what each window of an episode is labelled by.

Advancement at time t over a window w (simulated seconds) is the displacement from t to
t + w projected on the patch heading at t: positive forward, negative backward. The
heading is the body axis averaged over the last stride up to t (`heading`): it does not
swing with the gait and uses no pose after t, so it cannot leak the label.

A window that reaches a flip is a failure: it is kept and labelled not traversable (the
robot fell), not dropped for lack of a future pose. Leaving the map edge is not a failure:
those episodes are censored and their last windows dropped (docs/patches.md).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.data.calibration_file import load_calibration
from krocktrav.errors import DataError
from krocktrav.files import read_json, read_parquet, write_json, write_parquet
from krocktrav.world.heightmap import Heightmap

DROP_REASONS = ("settle", "ramp_in", "flipped", "edge", "window_past_end")
# End reasons (topics.END_REASONS) that are a failure of the robot, not a censoring.
FAILURE_END_REASONS = ("flipped",)
_KEYS = ("map", "seed", "episode")


def _sorted_runs(df: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Row order sorted by (episode, t), the sorted episode ids and times, and a key that
    places every episode on one increasing axis (episodes offset far apart in time)."""
    keys = [k for k in _KEYS if k in df.columns]
    run = (
        df.groupby(keys, sort=False, observed=True).ngroup().to_numpy()
        if keys
        else np.zeros(len(df), np.int64)
    )
    t = df["t"].to_numpy()
    order = np.lexsort((t, run))
    run_s, t_s = run[order], t[order]
    span = (t_s.max() - t_s.min() + 1e3) if len(t_s) else 1.0
    return order, run_s, t_s, span


def heading(df: pd.DataFrame, window_s: float) -> np.ndarray:
    """Per row, the circular mean of the body-axis yaw over (t - window_s, t] of its episode.

    Time-weighted (trapezoid on the logged poses, the window's start interpolated), so a
    window of one stride cancels the gait's swing whatever the pose rate; shorter at the
    start of an episode, the yaw itself at its first pose. Uses no pose after t.
    """
    order, run_s, t_s, span = _sorted_runs(df)
    yaw = df["yaw"].to_numpy()[order]
    key = run_s * span + t_s
    same = np.r_[False, run_s[1:] == run_s[:-1]]
    dt = np.where(same, np.r_[0.0, np.diff(t_s)], 0.0)
    out_s = np.empty(len(df))
    first = np.flatnonzero(~same)
    # Start of each row's window, clamped to its episode's first pose.
    start_key = np.maximum(key - window_s, key[first][np.cumsum(~same) - 1])
    comps = []
    for f in (np.cos, np.sin):
        v = f(yaw)
        seg = np.where(same, 0.5 * (v + np.r_[v[:1], v[:-1]]) * dt, 0.0)
        integral = np.cumsum(seg)
        comps.append(integral - np.interp(start_key, key, integral))
    c, s = comps
    empty = (c == 0) & (s == 0)
    out_s[:] = np.where(empty, yaw, np.arctan2(s, c))
    out = np.empty(len(df))
    out[order] = out_s
    return out


def advancement(
    df: pd.DataFrame,
    window_s: float,
    rate_hz: float | None = None,
    heading_col: str = "yaw",
) -> np.ndarray:
    """Signed advancement per row over `window_s`, NaN where t + window is not logged.

    Rows are grouped by (map, seed, episode) where those columns exist; within an episode
    the future pose is found by simulated time, not by row count. The displacement is
    projected on column `heading_col` at t.
    """
    order, run_s, t_s, span = _sorted_runs(df)
    # Match t + w within half a sample period of the log's rate.
    if rate_hz is None:
        steps = np.diff(t_s)[np.diff(run_s) == 0]
        rate_hz = 1.0 / np.median(steps) if len(steps) else 1.0
    tol = 0.5 / rate_hz
    key = run_s * span + t_s
    j = np.searchsorted(key, key + window_s - tol)
    j_ok = j < len(key)
    j = np.minimum(j, len(key) - 1)
    ok = j_ok & (run_s[j] == run_s) & (np.abs(t_s[j] - (t_s + window_s)) <= tol)
    x, y, h = (df[c].to_numpy()[order] for c in ("x", "y", heading_col))
    adv_s = (x[j] - x) * np.cos(h) + (y[j] - y) * np.sin(h)
    adv_s[~ok] = np.nan
    out = np.empty(len(df))
    out[order] = adv_s
    return out


def tilt(df: pd.DataFrame) -> np.ndarray:
    """Angle between the body's up axis and world z from the ZYX roll and pitch:
    cos(tilt) = cos(roll) cos(pitch). Pitch and roll alike (a test on |pitch| never fires:
    arcsin keeps it within +-pi/2).

    The label path's flip test. The simulator and the probe take the same angle from the
    quaternion (`krocktrav.sim.robot.tilt`): equal in exact arithmetic but not to the last
    bit (about 1e-13 rad apart), so each keeps its own formula."""
    c = np.cos(df["roll"].to_numpy()) * np.cos(df["pitch"].to_numpy())
    return np.arccos(np.clip(c, -1.0, 1.0))


def clean(
    df: pd.DataFrame,
    hm_bounds: tuple[float, float, float, float],
    cleaning: dict,
    window_s: float,
    steady_start_s: float | None = None,
    heading_window_s: float | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Heading, advancement and failure flag plus the rows that survive cleaning, and per
    episode the rows dropped for each reason (and the failure windows kept).

    Drop reasons, in the order applied: the settle period at each episode start (t <
    `drop_first_s`); the gait's ramp-in (t < `steady_start_s`, from the calibration);
    everything from the first flip (tilt past `max_tilt_rad`, or the end of an episode the
    simulator ended as flipped); everything from the first time the robot comes within the
    edge margin; rows whose window reaches past the end of a censored episode. Rows whose
    window reaches a flip are kept with `failure` set (labelled not traversable) and
    `advancement` up to the flip. `heading_window_s` None projects on the pose's yaw.
    """
    keys = list(_KEYS)
    missing = [k for k in keys if k not in df.columns]
    if missing:
        raise DataError(f"pose table has no {missing} column(s): cannot tell episodes apart")
    df = df.copy()
    groups = [df[k] for k in keys]
    t = df["t"].to_numpy()
    df["heading"] = df["yaw"] if heading_window_s is None else heading(df, heading_window_s)
    df["advancement"] = advancement(df, window_s, heading_col="heading")
    xmin, xmax, ymin, ymax = hm_bounds
    x, y = df["x"].to_numpy(), df["y"].to_numpy()
    edge_d = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])
    near = pd.Series(edge_d < cleaning["edge_margin_m"], index=df.index)
    after_edge = near.groupby(groups, observed=True).cummax().to_numpy()
    flip = tilt(df) > cleaning["max_tilt_rad"]
    if "end_reason" in df.columns:
        ended = df["end_reason"].astype(str).isin(FAILURE_END_REASONS).to_numpy()
        flip |= ended & (t >= df["end_s"].to_numpy() - 1e-9)
    flip_s = pd.Series(flip, index=df.index)
    after_flip = flip_s.groupby(groups, observed=True).cummax().to_numpy()
    # The first flipped pose of each row's episode (time and position), where there is one.
    first = df[flip].sort_values("t").groupby(keys, observed=True).head(1)
    at = df[keys].merge(
        first[[*keys, "t", "x", "y"]].rename(columns={"t": "ft", "x": "fx", "y": "fy"}),
        how="left",
        on=keys,
    )
    ft, fx, fy = (at[c].to_numpy() for c in ("ft", "fx", "fy"))
    failure = ~after_flip & (ft - t <= window_s + 1e-9)  # NaN ft (no flip) compares False
    h = df["heading"].to_numpy()
    to_flip = (fx - x) * np.cos(h) + (fy - y) * np.sin(h)
    df["advancement"] = np.where(failure, to_flip, df["advancement"].to_numpy())
    df["failure"] = failure
    masks = {
        "settle": t < cleaning["drop_first_s"],
        "ramp_in": t < (steady_start_s or 0.0),
        "flipped": after_flip,
        "edge": after_edge,
        "window_past_end": np.isnan(df["advancement"].to_numpy()),
    }
    keep = np.ones(len(df), bool)
    counts = {"rows_in": keep.copy()}
    for reason in DROP_REASONS:
        counts[reason] = keep & masks[reason]
        keep &= ~masks[reason]
    counts["rows_out"] = keep
    counts["failure_window"] = keep & failure
    table = pd.DataFrame(counts).astype(np.int64)
    for k in keys:
        table[k] = df[k].to_numpy()
    per_episode = table.groupby(keys, observed=True).sum().reset_index()
    if "end_reason" in df.columns:
        ends = df.groupby(keys, observed=True)["end_reason"].first().astype(str).reset_index()
        per_episode = per_episode.merge(ends, on=keys, how="left")
    return df[keep].reset_index(drop=True), per_episode


COUNTS = ("rows_in", *DROP_REASONS, "rows_out", "failure_window")


def totals(per_episode: pd.DataFrame) -> dict[str, int]:
    return {k: int(per_episode[k].sum()) for k in COUNTS}


def run(
    cfg: dict,
    logs_parquet: str,
    heightmap_path: str,
    calibration_path: str,
    out_parquet: str,
    drops_json: str,
):
    df = read_parquet(logs_parquet)
    if df.empty:
        raise DataError(f"{logs_parquet}: log has no rows")
    if "end_reason" not in df.columns:
        raise DataError(
            f"{logs_parquet}: pose table has no 'end_reason' column (written by an older "
            "`krocktrav poses`?): rerun the poses rule"
        )
    cal = load_calibration(calibration_path)
    hm = Heightmap.load(heightmap_path, mmap=True)
    window = cfg["advancement"]["window_s"]
    cleaned, per_episode = clean(
        df, hm.bounds, cfg["cleaning"], window, cal["steady_start_s"], cal["heading_window_s"]
    )
    # Keep what downstream stages need; joints stay in the log Parquet.
    cols = [*_KEYS, "t", "x", "y", "z", "roll", "pitch", "yaw", "heading"]
    write_parquet(out_parquet, cleaned[[*cols, "advancement", "failure"]])
    write_json(
        drops_json,
        {
            "window_s": window,
            "steady_start_s": cal["steady_start_s"],
            "heading_window_s": cal["heading_window_s"],
            **totals(per_episode),
            "episodes": per_episode.astype({"map": str}).to_dict("records"),
        },
    )


def summarise_drops(drops_jsons: list[str], out_csv: str) -> pd.DataFrame:
    """One row per run (map, seed, episode): how it ended, rows in, dropped per reason,
    rows out, and the failure windows among them (kept, labelled not traversable)."""
    from krocktrav.files import atomic_path

    rows = [r for p in drops_jsons for r in read_json(p)["episodes"]]
    table = pd.DataFrame(rows, columns=[*_KEYS, "end_reason", *COUNTS])
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    return table
