"""Flat-ground calibration: how far Krock walks per window on flat ground.

The patch size (how far ahead a patch must reach) and the default label threshold come
from it (docs/patches.md).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.data.advancement import clean
from krocktrav.errors import DataError
from krocktrav.io import read_json, read_parquet, write_json
from krocktrav.world.heightmap import Heightmap

CALIBRATION_WINDOWS_S = (1.0, 2.0, 3.0)


def calibrate(cfg: dict, logs_parquets: list[str], heightmap_path: str, out_json: str) -> dict:
    """Flat-ground advancement per window: the patch size and default threshold come from it."""
    df = pd.concat([read_parquet(p) for p in logs_parquets], ignore_index=True)
    if df.empty:
        raise DataError(f"calibration logs {logs_parquets} have no rows")
    bounds = Heightmap.load(heightmap_path, mmap=True).bounds
    window = cfg["advancement"]["window_s"]
    result = {"window_s": window, "windows": {}}
    for w in sorted({*CALIBRATION_WINDOWS_S, window}):
        cleaned, _ = clean(df, bounds, cfg["cleaning"], w)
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


def load_calibration(path: str) -> dict:
    cal = read_json(path)
    for key in ("window_s", "mean_advancement_m", "max_advancement_m"):
        if key not in cal:
            raise DataError(f"{path}: calibration has no '{key}'")
    return cal
