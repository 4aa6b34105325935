"""Oriented heightmap patches around each pose, labelled by advancement.

Layout (docs/patches.md): the robot moves left to right. Column c samples the point
``s = -behind_m + c * res`` metres along the heading from the pose, row r the point
``l = (rows - 1) / 2 * res - r * res`` metres to the robot's left (row 0 is the left
edge). ``behind_m`` is the body behind the pose (measured length minus the head offset),
``ahead_m`` the head plus the calibrated maximum flat-ground advancement over the
window. Patches are square. Heights are relative to the terrain height at the pose
itself (bilinear), not at the patch centre.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from .heightmap import Heightmap
from .io import write_json, write_npy, write_parquet

# cv2.remap needs map dimensions below 32767 rows: cut in blocks of patches.
_MAX_ROWS = 32000


@dataclass(frozen=True)
class PatchGeometry:
    resolution_m: float
    behind_m: float
    ahead_m: float
    pixels: int  # patches are pixels x pixels

    @property
    def pose_col(self) -> float:
        return self.behind_m / self.resolution_m

    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward (s) and leftward (l) offsets in metres of every pixel, shape (pixels, pixels)."""
        n, res = self.pixels, self.resolution_m
        forward = -self.behind_m + np.arange(n) * res
        left = (n - 1) / 2 * res - np.arange(n) * res
        return np.meshgrid(forward, left)  # S[r, c] = forward[c], L[r, c] = left[r]


def geometry(robot_geometry: dict, calibration: dict, resolution_m: float) -> PatchGeometry:
    behind = robot_geometry["length_m"] - robot_geometry["head_offset_m"]
    ahead = robot_geometry["head_offset_m"] + calibration["max_advancement_m"]
    if behind <= 0 or ahead <= 0:
        raise ValueError(f"patch geometry: behind {behind} m and ahead {ahead} m must be > 0 "
                         f"(robot {robot_geometry}, calibration max advancement "
                         f"{calibration['max_advancement_m']} m)")
    pixels = int(round((behind + ahead) / resolution_m)) + 1
    return PatchGeometry(resolution_m, behind, ahead, pixels)


def cut(hm: Heightmap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, geo: PatchGeometry,
        fill_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Patches (n, pixels, pixels) float32 relative to the height at each pose, and the
    fraction of each patch that fell outside the map (those pixels hold `fill_m`)."""
    x, y, yaw = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (x, y, yaw))
    n, p = len(x), geo.pixels
    S, L = geo.offsets()
    out = np.empty((n, p, p), np.float32)
    outside = np.empty(n, np.float32)
    per_block = max(1, _MAX_ROWS // p)
    heights = np.ascontiguousarray(hm.heights, dtype=np.float32)
    for b in range(0, n, per_block):
        sl = slice(b, min(n, b + per_block))
        c, s = np.cos(yaw[sl])[:, None, None], np.sin(yaw[sl])[:, None, None]
        wx = x[sl, None, None] + S * c - L * s
        wy = y[sl, None, None] + S * s + L * c
        col, row = hm.to_pixel(wx, wy)
        block = cv2.remap(heights, col.astype(np.float32).reshape(-1, p),
                          row.astype(np.float32).reshape(-1, p), cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))
        out[sl] = block.reshape(-1, p, p)
    out -= hm.height_at(x, y).astype(np.float32)[:, None, None]
    nan = np.isnan(out)
    outside[:] = nan.mean(axis=(1, 2))
    out[nan] = fill_m
    return out, outside


def cut_loop(hm: Heightmap, x, y, yaw, geo: PatchGeometry, fill_m: float = 0.0) -> np.ndarray:
    """The straightforward one-patch-at-a-time version (benchmark baseline and test oracle)."""
    S, L = geo.offsets()
    out = []
    for xi, yi, ti in zip(x, y, yaw, strict=True):
        wx = xi + S * np.cos(ti) - L * np.sin(ti)
        wy = yi + S * np.sin(ti) + L * np.cos(ti)
        col, row = hm.to_pixel(wx, wy)
        ny, nx = hm.shape
        inside = (col >= 0) & (col <= nx - 1) & (row >= 0) & (row <= ny - 1)
        patch = np.where(inside, hm.height_at(wx, wy) - hm.height_at(xi, yi), fill_m)
        out.append(patch.astype(np.float32))
    return np.stack(out)


def subsample(df: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """Keep the first pose of every 1 / rate_hz simulated seconds of each episode."""
    bins = np.floor(df["t"].to_numpy() * rate_hz + 1e-9).astype(np.int64)
    keys = [k for k in ("map", "seed", "episode") if k in df.columns]
    first = ~pd.DataFrame({**{k: df[k].to_numpy() for k in keys}, "bin": bins}).duplicated()
    return df[first.to_numpy()].reset_index(drop=True)


def threshold_m(patches_cfg: dict, calibration: dict) -> float:
    if patches_cfg["threshold_m"] is not None:
        return float(patches_cfg["threshold_m"])
    return float(patches_cfg["threshold_fraction"] * calibration["mean_advancement_m"])


def run(cfg: dict, heightmap_path: str, advancement_parquets: list[str], calibration_path: str,
        out_dir: str) -> None:
    from .advancement import load_calibration
    from .robot import body_geometry

    pcfg = cfg["patches"]
    hm = Heightmap.load(heightmap_path)
    cal = load_calibration(calibration_path)
    geo = geometry(body_geometry(cfg["robot"]["urdf"]), cal, pcfg["resolution_m"])
    frames = [pd.read_parquet(p) for p in advancement_parquets]
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    if df.empty:
        raise ValueError(f"no clean poses in {advancement_parquets}: nothing to cut "
                         f"(see the .drops.json beside them)")
    df = subsample(df, pcfg["rate_hz"])
    xmin, xmax, ymin, ymax = hm.bounds
    on_map = ((df["x"] >= xmin) & (df["x"] <= xmax) & (df["y"] >= ymin) & (df["y"] <= ymax))
    skipped = {"pose_outside_map": int((~on_map).sum())}
    df = df[on_map.to_numpy()].reset_index(drop=True)
    patches, outside = cut(hm, df["x"], df["y"], df["yaw"], geo, pcfg["fill_m"])
    thr = threshold_m(pcfg, cal)
    samples = df[["map", "seed", "episode", "t", "x", "y", "yaw", "advancement"]].copy()
    samples["label"] = (samples["advancement"] > thr).astype(np.int8)
    samples["outside_fraction"] = outside
    out = Path(out_dir)
    write_npy(out / "patches.npy", patches)
    write_parquet(out / "samples.parquet", samples)
    write_json(out / "geometry.json", {**asdict(geo), "threshold_m": thr,
                                       "window_s": cal["window_s"], "skipped": skipped,
                                       "samples": int(len(samples))})


def load(patch_dir: str | os.PathLike, mmap: bool = True) -> tuple[np.ndarray, pd.DataFrame]:
    d = Path(patch_dir)
    return (np.load(d / "patches.npy", mmap_mode="r" if mmap else None),
            pd.read_parquet(d / "samples.parquet"))
