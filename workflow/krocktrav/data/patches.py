"""Oriented heightmap patches around each pose, labelled by advancement.

Layout (docs/patches.md): the robot moves left to right. Column c samples the point
``s = -behind_m + c * res`` metres along the heading from the pose, row r the point
``l = (pixels - 1) / 2 * res - r * res`` metres to the robot's left (row 0 is the left
edge). The heading is the stride-averaged body axis (advancement.heading). ``behind_m``
covers the whole body behind the pose over a gait cycle (the hind feet included, measured
by driving the model), ``ahead_m`` its front plus the calibrated maximum flat-ground
advancement over the window; both are rounded up to whole pixels so that the pose falls
exactly on pixel ``(pose_row, pose_col)``. Patches are square with an odd side. Heights
are relative to the terrain height at the pose itself (bilinear), not at the patch centre.
"""

from __future__ import annotations

import os
import sys
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from krocktrav.data.patch_geometry import PatchGeometry, geometry
from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import read_npy, read_parquet, write_json, write_npy, write_parquet
from krocktrav.world.heightmap import Heightmap

# A patch pixel is inside the map when its map coordinate lies in [0, n - 1] up to this
# many pixels: points on the last sample must not flip to "outside" through rounding.
_EDGE_EPS_PX = 1e-6
# Patches post-processed together: about this many bytes, so they are still in the
# core's cache (L2) when their pose height is subtracted.
_BLOCK_BYTES = 1 << 20


def _check_poses(hm: Heightmap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> None:
    if not (len(x) == len(y) == len(yaw)):
        raise DataError(f"poses: x, y, yaw lengths differ ({len(x)}, {len(y)}, {len(yaw)})")
    bad = ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(yaw))
    if bad.any():
        raise DataError(
            f"poses: {int(bad.sum())} of {len(x)} have a NaN or infinite x, y or "
            f"yaw (first at index {int(np.argmax(bad))})"
        )
    xmin, xmax, ymin, ymax = hm.bounds
    off = (x < xmin) | (x > xmax) | (y < ymin) | (y > ymax)
    if off.any():
        i = int(np.argmax(off))
        raise DataError(
            f"poses: {int(off.sum())} of {len(x)} lie outside the map "
            f"x [{xmin}, {xmax}], y [{ymin}, {ymax}] m (first: index {i} at "
            f"({x[i]:.3f}, {y[i]:.3f})); drop them first (patches.run counts them)"
        )


def affine(
    hm: Heightmap, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, geo: PatchGeometry
) -> np.ndarray:
    """Per pose, the 2x3 matrix taking patch pixel (c, r) to fractional map pixel (col, row).

    From wx = x + s cos - l sin, wy = y + s sin + l cos with s = -behind + c res and
    l = half - r res, divided by the map resolution (this is where a map of another
    resolution is resampled to the patch resolution).
    """
    k = geo.resolution_m / hm.resolution
    c, s = np.cos(yaw), np.sin(yaw)
    b, h = geo.behind_m, geo.half_width_m
    m = np.empty((len(x), 2, 3))
    m[:, 0, 0], m[:, 0, 1] = k * c, k * s
    m[:, 1, 0], m[:, 1, 1] = k * s, -k * c
    m[:, 0, 2] = (x - hm.origin[0] - b * c - h * s) / hm.resolution
    m[:, 1, 2] = (y - hm.origin[1] - b * s + h * c) / hm.resolution
    return m


def _edge_patches(m: np.ndarray, p: int, shape: tuple[int, int]) -> np.ndarray:
    """Patches with a corner off the map: only those can have outside pixels (convexity)."""
    ny, nx = shape
    corners = np.array([[0, 0, 1], [p - 1, 0, 1], [0, p - 1, 1], [p - 1, p - 1, 1]], float)
    cc = m @ corners.T  # (n, 2, 4): col and row of the four corners
    hi = np.array([nx - 1, ny - 1])[None, :, None] + _EDGE_EPS_PX
    return ((cc < -_EDGE_EPS_PX) | (cc > hi)).any(axis=(1, 2))


def _inside_columns(
    m: np.ndarray, grid: np.ndarray, shape: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """For each patch (m: (k, 2, 3)) and patch row, the column range [lo, hi] on the map.

    Along a patch row the map coordinate is linear in the column, u = a c + b, so the
    columns with -eps <= u <= n - 1 + eps form one interval; intersecting the col and row
    intervals costs (k, p) work instead of (k, p, p).
    """
    ny, nx = shape
    lo = np.full((len(m), len(grid)), -np.inf)
    hi = np.full((len(m), len(grid)), np.inf)
    for axis, n in ((0, nx), (1, ny)):
        a = m[:, axis, 0, None]  # (k, 1): change per column
        b = m[:, axis, 1, None] * grid + m[:, axis, 2, None]  # (k, p): value at column 0
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = (-_EDGE_EPS_PX - b) / a, (n - 1 + _EDGE_EPS_PX - b) / a
        flat_in = (b >= -_EDGE_EPS_PX) & (b <= n - 1 + _EDGE_EPS_PX)  # for a == 0
        c_lo = np.where(a > 0, t0, np.where(a < 0, t1, np.where(flat_in, -np.inf, np.inf)))
        c_hi = np.where(a > 0, t1, np.where(a < 0, t0, np.where(flat_in, np.inf, -np.inf)))
        lo, hi = np.maximum(lo, c_lo), np.minimum(hi, c_hi)
    return lo, hi


def cut(
    hm: Heightmap, x, y, yaw, geo: PatchGeometry, fill_m: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Patches (n, pixels, pixels) float32 relative to the height at each pose, and the
    fraction of each patch that fell outside the map (those pixels hold `fill_m`).

    Bilinear sub-pixel sampling of the map's own float32 array (the one the simulator was
    given). One cv2.warpAffine per patch: OpenCV computes the rotated coordinates itself,
    so no coordinate arrays are built; the per-pixel work is all in C. Poses outside the
    map raise (run() drops and counts them before cutting).
    """
    x, y, yaw = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (x, y, yaw))
    _check_poses(hm, x, y, yaw)
    n, p = len(x), geo.pixels
    out = np.empty((n, p, p), np.float32)
    outside = np.zeros(n, np.float32)
    if n == 0:
        return out, outside
    heights = np.ascontiguousarray(hm.heights, dtype=np.float32)
    m = affine(hm, x, y, yaw, geo)
    h0 = hm.height_at(x, y).astype(np.float32)
    edge = _edge_patches(m, p, hm.shape)
    grid = np.arange(p, dtype=np.float64)
    # BORDER_REPLICATE = the clamped bilinear of Heightmap.height_at; pixels beyond the
    # edge are overwritten with the fill below, so the border choice only matters on it.
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    size, border, warp = (p, p), cv2.BORDER_REPLICATE, cv2.warpAffine
    block = max(1, _BLOCK_BYTES // (4 * p * p))
    for b in range(0, n, block):
        e = min(n, b + block)
        for i in range(b, e):
            warp(heights, m[i], size, dst=out[i], flags=flags, borderMode=border)
        blk = out[b:e]
        np.subtract(blk, h0[b:e, None, None], out=blk)  # while the block is in cache
        ei = np.flatnonzero(edge[b:e]) + b
        if len(ei):
            lo, hi = _inside_columns(m[ei], grid, hm.shape)  # (k, p): per patch row
            off = (grid < lo[:, :, None]) | (grid > hi[:, :, None])
            for j, i in enumerate(ei):
                np.copyto(out[i], fill_m, where=off[j])
            first, last = np.ceil(np.maximum(lo, 0)), np.floor(np.minimum(hi, p - 1))
            inside = np.maximum(last - first + 1, 0).sum(axis=1)
            outside[ei] = 1 - inside / (p * p)
    return out, outside


def cut_loop(hm: Heightmap, x, y, yaw, geo: PatchGeometry, fill_m: float = 0.0) -> np.ndarray:
    """The straightforward one-patch-at-a-time version (benchmark baseline and test oracle)."""
    S, L = geo.offsets()
    ny, nx = hm.shape
    out = []
    for xi, yi, ti in zip(x, y, yaw, strict=True):
        wx = xi + S * np.cos(ti) - L * np.sin(ti)
        wy = yi + S * np.sin(ti) + L * np.cos(ti)
        col, row = hm.to_pixel(wx, wy)
        e = _EDGE_EPS_PX
        inside = (col >= -e) & (col <= nx - 1 + e) & (row >= -e) & (row <= ny - 1 + e)
        patch = np.where(inside, hm.height_at(wx, wy) - hm.height_at(xi, yi), fill_m)
        out.append(patch.astype(np.float32))
    return np.stack(out) if out else np.empty((0, geo.pixels, geo.pixels), np.float32)


def subsample(df: pd.DataFrame, rate_hz: float) -> pd.DataFrame:
    """Keep the first pose of every 1 / rate_hz simulated seconds of each episode, counted
    from the episode's first clean pose (its steady start: cleaning drops the ramp-in).

    Consecutive 50 Hz poses see nearly the same patch and label; keeping fewer makes the
    samples closer to independent. Bins counted from t = 0 put the first sample wherever
    the steady start falls in its bin, often a pose or two before the next bin's. A rate
    at or above the pose rate keeps every pose.
    """
    if not rate_hz > 0:
        raise DataError(f"patches.rate_hz must be > 0, got {rate_hz}")
    keys = [k for k in ("map", "seed", "episode") if k in df.columns]
    t = df["t"].to_numpy()
    t0 = df.groupby(keys)["t"].transform("min").to_numpy() if keys else t.min(initial=0.0)
    bins = np.floor((t - t0) * rate_hz + 1e-9).astype(np.int64)
    first = ~pd.DataFrame({**{k: df[k].to_numpy() for k in keys}, "bin": bins}).duplicated()
    return df[first.to_numpy()].reset_index(drop=True)


def threshold_m(patches_cfg: dict, calibration: dict) -> float:
    """Traversable iff advancement > this. Default: threshold_fraction x the calibrated
    mean flat-ground advancement over the window (0.28: the reference's 0.20 m of 0.71 m)."""
    if patches_cfg.get("threshold_m") is not None:
        thr = float(patches_cfg["threshold_m"])
    else:
        thr = float(patches_cfg["threshold_fraction"] * calibration["mean_advancement_m"])
    if thr >= calibration["max_advancement_m"]:
        raise DataError(
            f"label threshold {thr:.3f} m >= the calibrated maximum flat-ground "
            f"advancement {calibration['max_advancement_m']:.3f} m over "
            f"{calibration['window_s']} s: no sample could be traversable"
        )
    return thr


def _read_runs(paths: list[str]) -> tuple[pd.DataFrame, list[str]]:
    frames, empty = [], []
    for p in paths:
        if not Path(p).exists():
            raise MissingFileError(f"advancement table {p} does not exist")
        f = read_parquet(p)
        (frames if len(f) else empty).append(f if len(f) else str(p))
    df = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    return df, empty


def run(
    cfg: dict,
    heightmap_path: str,
    advancement_parquets: list[str],
    calibration_path: str,
    out_dir: str,
    drops_jsons: list[str] | None = None,
    terrain_footprint: str | None = None,
) -> dict:
    """Cut and label the patches of one map; returns what geometry.json holds.

    `drops_jsons` (the .drops.json beside each advancement table) give the map's episode
    count by end reason (flips) and its cleaning counts, for the dataset card;
    `terrain_footprint` (footprint.json, data.footprint) the body's reach on the training
    maps, which widens the patch (data.patch_geometry.geometry)."""
    from krocktrav.data.calibration_file import load_calibration
    from krocktrav.files import read_json

    pcfg = cfg["patches"]
    hm = Heightmap.load(heightmap_path, nodata=True)
    cal = load_calibration(calibration_path)
    footprint = cal["footprint"]
    terrain = read_json(terrain_footprint) if terrain_footprint else None
    geo = geometry(footprint, cal, pcfg["resolution_m"], terrain)
    thr = threshold_m(pcfg, cal)
    df, empty = _read_runs(advancement_parquets)
    if df.empty:
        raise DataError(
            f"no clean poses in any of {advancement_parquets}: nothing to cut "
            f"(see the .drops.json beside them)"
        )
    poses_in = len(df)
    df = subsample(df, pcfg["rate_hz"])
    xmin, xmax, ymin, ymax = hm.bounds
    xs, ys = df["x"].to_numpy(), df["y"].to_numpy()
    finite = np.isfinite(xs) & np.isfinite(ys) & np.isfinite(df["heading"].to_numpy())
    on_map = finite & (xs >= xmin) & (xs <= xmax) & (ys >= ymin) & (ys <= ymax)
    skipped = {
        "empty_runs": len(empty),
        "pose_not_finite": int((~finite).sum()),
        "pose_outside_map": int((finite & ~on_map).sum()),
    }
    df = df[on_map].reset_index(drop=True)
    if df.empty:
        raise DataError(
            f"{heightmap_path}: every pose is off the map or not finite "
            f"({skipped}); the advancement tables do not belong to this map?"
        )
    # Oriented by the stride-averaged heading, the one advancement is projected on.
    patches, outside = cut(hm, df["x"], df["y"], df["heading"], geo, pcfg["fill_m"])
    keep = outside <= pcfg["max_outside_fraction"]
    skipped["patch_off_map"] = int((~keep).sum())
    if not keep.all():
        patches, outside, df = patches[keep], outside[keep], df[keep].reset_index(drop=True)
    cols = ["map", "seed", "episode", "t", "x", "y", "yaw", "heading", "advancement"]
    samples = df[cols].copy()
    samples["failure"] = df["failure"].to_numpy(bool)
    # A window that reaches a flip is not traversable, however far the robot got.
    samples["label"] = ((samples["advancement"] > thr) & ~samples["failure"]).astype(np.int8)
    samples["outside_fraction"] = outside
    samples["touches_nodata"] = touches_nodata(hm, df["x"], df["y"], df["heading"], geo)
    out = Path(out_dir)
    write_npy(out / "patches.npy", patches)
    write_parquet(out / "samples.parquet", samples)
    info = {
        **asdict(geo),
        "pose_row": geo.pose_row,
        "pose_col": geo.pose_col,
        "threshold_m": thr,
        "window_s": cal["window_s"],
        "max_advancement_m": cal["max_advancement_m"],
        "fill_m": pcfg["fill_m"],
        "max_outside_fraction": pcfg["max_outside_fraction"],
        "rate_hz": pcfg["rate_hz"],
        "steady_start_s": cal["steady_start_s"],
        "heading_window_s": cal["heading_window_s"],
        "footprint": footprint,
        "terrain_footprint": terrain and {k: v for k, v in terrain.items() if k != "maps"},
        "poses_in": poses_in,
        "poses_subsampled": int(len(on_map)),
        "skipped": skipped,
        "empty_run_files": empty,
        "samples": int(len(samples)),
        "traversable": int(samples["label"].sum()),
        "failure_windows": int(samples["failure"].sum()),
        "with_outside_pixels": int((outside > 0).sum()),
        **_episode_counts(drops_jsons or []),
    }
    write_json(out / "geometry.json", info)
    # The rule's log: skips are reported, never silent.
    print(
        f"patches {out}: {len(samples)} samples ({info['traversable']} traversable) from "
        f"{poses_in} poses at {pcfg['rate_hz']} Hz; {geo.pixels}x{geo.pixels} px; "
        f"skipped {skipped}",
        file=sys.stderr,
    )
    return info


def _episode_counts(drops_jsons: list[str]) -> dict:
    """Simulated episodes of the map by end reason, and the cleaning counts (pose rows)."""
    from krocktrav.data.advancement import COUNTS
    from krocktrav.files import read_json
    from krocktrav.sim.topics import CAMPAIGN_END_REASONS

    episodes = [e for p in drops_jsons for e in read_json(p)["episodes"]]
    ends = pd.Series([e.get("end_reason", "time") for e in episodes], dtype=object)
    return {
        "episodes": {
            "simulated": len(episodes),
            **{r: int((ends == r).sum()) for r in CAMPAIGN_END_REASONS},
        },
        "cleaning": {k: int(sum(e[k] for e in episodes)) for k in COUNTS},
    }


def nodata_support(hm: Heightmap) -> np.ndarray:
    """support[r, c]: the cell between samples (r, c) and (r + 1, c + 1) has a no-data
    corner, i.e. bilinear sampling inside it draws on no-data."""
    m = np.pad(hm.nodata, ((0, 1), (0, 1)), mode="edge")
    return m[:-1, :-1] | m[1:, :-1] | m[:-1, 1:] | m[1:, 1:]


def nodata_at(support: np.ndarray, col: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Whether bilinear sampling at fractional map pixel (col, row) draws on no-data. A
    coordinate within _EDGE_EPS_PX of a sample counts the cells on both sides, so that
    rounding never flips the answer between callers (patches here, maps in use.travmap)."""
    ny, nx = support.shape
    e = _EDGE_EPS_PX
    c0, c1 = (np.clip(np.floor(col + d), 0, nx - 1).astype(np.int64) for d in (-e, e))
    r0, r1 = (np.clip(np.floor(row + d), 0, ny - 1).astype(np.int64) for d in (-e, e))
    return support[r0, c0] | support[r0, c1] | support[r1, c0] | support[r1, c1]


def touches_nodata(hm: Heightmap, x, y, yaw, geo: PatchGeometry) -> np.ndarray:
    """Whether each pose's patch draws on a no-data cell of the map (hm.nodata): some
    patch pixel's bilinear sampling does (nodata_at). Float64 coordinates (affine); only
    poses within reach of no-data are looked at."""
    x, y, yaw = (np.asarray(v, dtype=np.float64).reshape(-1) for v in (x, y, yaw))
    out = np.zeros(len(x), bool)
    if hm.nodata is None or not hm.nodata.any() or len(x) == 0:
        return out
    ny, nx = hm.shape
    support = nodata_support(hm)
    far = cv2.distanceTransform((~hm.nodata).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    # Farthest patch pixel from the pose, in map pixels, with rounding to spare.
    reach = np.hypot(max(geo.behind_m, geo.ahead_m), geo.half_width_m) / hm.resolution + 3
    c, r = hm.to_pixel(x, y)
    near = far[
        np.clip(np.rint(r), 0, ny - 1).astype(int), np.clip(np.rint(c), 0, nx - 1).astype(int)
    ]
    cand = np.flatnonzero(near <= reach)
    p = geo.pixels
    cc, rr = (g.ravel().astype(np.float64) for g in np.meshgrid(np.arange(p), np.arange(p)))
    for b in range(0, len(cand), 256):
        i = cand[b : b + 256]
        a = affine(hm, x[i], y[i], yaw[i], geo)
        col = a[:, 0, 0, None] * cc + a[:, 0, 1, None] * rr + a[:, 0, 2, None]
        row = a[:, 1, 0, None] * cc + a[:, 1, 1, None] * rr + a[:, 1, 2, None]
        out[i] = nodata_at(support, col, row).any(axis=1)
    return out


def load(patch_dir: str | os.PathLike, mmap: bool = True) -> tuple[np.ndarray, pd.DataFrame]:
    d = Path(patch_dir)
    return (
        read_npy(d / "patches.npy", mmap=mmap),
        read_parquet(d / "samples.parquet"),
    )
