"""The values of an oriented traversability map (`TravMap`) of one heightmap held in
memory: the grid, which poses are known, and the two ways to get the values (`compute`).

The map is sampled on a grid of every `stride_px`-th map sample (origin: the map's
sample (0, 0)) at K headings 2 pi k / K (yaw 0 along +x, counter-clockwise). A value is
the probability the model gives the patch of one real pose; a pose whose patch leaves the
map or touches no-data is unknown (NaN), never a confident value.

Two ways to get the values (docs/travmap.md):

- one pass (models with `dense_logits`, e.g. `onepass`): per heading the map is rotated
  once into a canvas whose rows and columns are the patch's (cv2.warpAffine, the sampling
  data.patches.cut uses), and the network runs over the canvas; the logit at lattice
  point (i, j) is the patch whose top-left canvas pixel is (stride i, stride j). Each
  grid point takes the lattice pose nearest to it (at most stride * resolution / sqrt(2)
  away, within the grid cell), so every value is exact for a pose that is there: equal
  to cutting and classifying that pose's patch.
- patches (every other model): the patch of every grid pose is cut (`data.patches.cut`)
  and classified in blocks.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from krocktrav.data.patches import (
    PatchGeometry,
    affine,
    cut,
    nodata_at,
    nodata_support,
    touches_nodata,
)
from krocktrav.errors import DataError
from krocktrav.world.heightmap import Heightmap

# Logged as use.travmap, the module that runs them: the log lines read as before.
log = logging.getLogger("krocktrav.use.travmap")

# Poses classified per block on the patch path: about 100 MB of float32 patches at 78 px.
_PATCH_BLOCK = 4096
# Canvas pixels per band on the one-pass path: bounds the network's memory (~0.3 GB).
_BAND_PIXELS = 1 << 22
# A patch pixel is inside the map when its map coordinate is in [0, n - 1] up to this
# (the same tolerance as data.patches).
_EDGE_EPS_PX = 1e-6


@dataclass
class TravMap:
    probability: np.ndarray  # (K, ny, nx) float32, NaN = unknown
    headings_rad: np.ndarray  # (K,)
    stride_px: int
    resolution_m: float  # grid spacing: stride_px x the map's resolution
    origin_m: tuple[float, float]  # world (x, y) of grid point (0, 0)
    method: str  # "one-pass" or "patches"
    pose_offset_max_m: float  # how far an evaluated pose may lie from its grid point
    seconds: float = 0.0
    info: dict = field(default_factory=dict)

    @property
    def minimum(self) -> np.ndarray:
        """Minimum over headings; unknown where any heading is (a missing heading could be
        the worst one)."""
        return self.probability.min(axis=0)

    @property
    def mean(self) -> np.ndarray:
        return self.probability.mean(axis=0)


def headings(k: int) -> np.ndarray:
    return 2 * np.pi * np.arange(k) / k


def geometry_of(predictor, source: str = "model") -> PatchGeometry:
    """The model's patch geometry; a model file without one cannot be applied to a map."""
    g = predictor.geometry
    missing = [k for k in ("pixels", "resolution_m", "behind_m", "ahead_m") if k not in g]
    if missing:
        raise DataError(f"{source}: the model file has no patch geometry {missing} (retrain it)")
    return PatchGeometry(
        float(g["resolution_m"]), float(g["behind_m"]), float(g["ahead_m"]), int(g["pixels"])
    )


def grid_xy(hm: Heightmap, stride_px: int) -> tuple[np.ndarray, np.ndarray]:
    """World x of the grid's columns and y of its rows: every stride_px-th map sample."""
    ny, nx = hm.shape
    return (
        hm.origin[0] + np.arange(0, nx, stride_px) * hm.resolution,
        hm.origin[1] + np.arange(0, ny, stride_px) * hm.resolution,
    )


def check_fits(hm: Heightmap, geo: PatchGeometry, source: str) -> None:
    """Refuse a map on which no pose at any heading has its whole patch (all unknown)."""
    side = (geo.pixels - 1) * geo.resolution_m
    sx, sy = hm.size_m
    if min(sx, sy) < side:
        need = math.ceil(side / hm.resolution - 1e-9) + 1
        raise DataError(
            f"{source}: the map is {sx:g} x {sy:g} m, smaller than one {side:g} m patch of "
            f"the model ({geo.pixels} px at {geo.resolution_m} m): every pose would be "
            f"unknown; it needs at least {side:g} x {side:g} m ({need} x {need} samples at "
            f"{hm.resolution:g} m)"
        )


def _inside(hm: Heightmap, m: np.ndarray, p: int) -> np.ndarray:
    """Whether each patch (affine matrices m) lies wholly on the map: its four corners do."""
    ny, nx = hm.shape
    corners = np.array([[0, 0, 1], [p - 1, 0, 1], [0, p - 1, 1], [p - 1, p - 1, 1]], float)
    cc = m @ corners.T  # (n, 2, 4): col and row of the corners
    hi = np.array([nx - 1, ny - 1])[None, :, None] + _EDGE_EPS_PX
    return ((cc >= -_EDGE_EPS_PX) & (cc <= hi)).all(axis=(1, 2))


def known(
    hm: Heightmap, x: np.ndarray, y: np.ndarray, yaw: float, geo: PatchGeometry, nodata=True
) -> np.ndarray:
    """Poses whose whole patch is on the map and (with `nodata`) touches no no-data cell
    (data.patches.touches_nodata)."""
    x, y = np.ravel(x), np.ravel(y)
    m = affine(hm, x, y, np.full(len(x), yaw), geo)
    ok = _inside(hm, m, geo.pixels)
    if nodata and hm.nodata is not None and hm.nodata.any():
        ok[ok] = ~touches_nodata(hm, x[ok], y[ok], np.full(int(ok.sum()), yaw), geo)
    return ok


# --------------------------------------------------------------------------- one pass


def _frame(yaw: float, geo: PatchGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (world) of the canvas columns (ahead) and rows (to the right)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c, s]), np.array([s, -c])


def lattice_poses(
    hm: Heightmap,
    geo: PatchGeometry,
    yaw: float,
    stride_px: int,
    step: int,
    anchor: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each grid point, the nearest pose of the heading's lattice: x, y (world) and the
    lattice indices i (canvas rows / step), j (canvas columns / step), each (ny, nx).

    Canvas pixel (R, C) is the world point origin + C res u + R res v (u ahead, v right);
    lattice pose (i, j) is the pose of the patch whose top-left pixel is (step i, step j),
    i.e. canvas pixel (step i + pose_row, step j + pose_col). The canvas origin is `anchor`
    (default the map's origin): a tile of a bigger map passes the whole map's, so its
    lattice, and so its values, are the whole map's."""
    ax, ay = hm.origin if anchor is None else anchor
    # Grid points relative to the anchor from whole sample counts: a tile (origin a whole
    # number of samples from the anchor) rounds its poses' ties as the whole map does.
    ny, nx = hm.shape
    oc, orow = (round(v) for v in hm.to_pixel(ax, ay))
    X, Y = np.meshgrid(
        (np.arange(0, nx, stride_px) - oc) * hm.resolution,
        (np.arange(0, ny, stride_px) - orow) * hm.resolution,
    )
    u, v = _frame(yaw, geo)
    res, pr, pc = geo.resolution_m, geo.pose_row, geo.pose_col
    j = np.rint(((X * u[0] + Y * u[1]) / res - pc) / step).astype(np.int64)
    i = np.rint(((X * v[0] + Y * v[1]) / res - pr) / step).astype(np.int64)
    C, R = step * j + pc, step * i + pr
    x = ax + res * (C * u[0] + R * v[0])
    y = ay + res * (C * u[1] + R * v[1])
    return x, y, i, j


def _canvas_matrix(hm: Heightmap, geo: PatchGeometry, yaw: float, r0: int, c0: int, anchor):
    """2 x 3 matrix from pixel (x, y) of the canvas window at (r0, c0) to map (col, row):
    col = k (C u_x + R v_x) + a_c, row = k (C u_y + R v_y) + a_r, with C = c0 + x,
    R = r0 + y and (a_c, a_r) the anchor's map pixel."""
    u, v = _frame(yaw, geo)
    k = geo.resolution_m / hm.resolution
    a_c, a_r = hm.to_pixel(*anchor)
    return np.array(
        [
            [k * u[0], k * v[0], k * (u[0] * c0 + v[0] * r0) + float(a_c)],
            [k * u[1], k * v[1], k * (u[1] * c0 + v[1] * r0) + float(a_r)],
        ]
    )


def _canvas(heights: np.ndarray, m: np.ndarray, h: int, w: int) -> np.ndarray:
    """The map bilinearly sampled over a canvas window (one cv2.warpAffine, clamped at the
    edge like Heightmap.height_at), float32 (h, w)."""
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    return cv2.warpAffine(heights, m, (w, h), flags=flags, borderMode=cv2.BORDER_REPLICATE)


def _window_touches_nodata(support, m, h, w, top, left, p) -> np.ndarray:
    """For patches with top-left canvas pixels (top, left) in a window: does any of their
    pixels sample no-data (the rule of data.patches.touches_nodata, per canvas pixel once,
    then p x p window sums of a summed-area table)."""
    X, Y = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    col = m[0, 0] * X + m[0, 1] * Y + m[0, 2]
    row = m[1, 0] * X + m[1, 1] * Y + m[1, 2]
    area = cv2.integral(nodata_at(support, col, row).astype(np.uint8))  # (h + 1, w + 1)
    bottom, right = top + p, left + p
    return (area[bottom, right] - area[top, right] - area[bottom, left] + area[top, left]) > 0


def _one_pass_heading(net, heights, hm, geo, yaw, i, j, ok, anchor) -> np.ndarray:
    """Logits of the lattice poses (i, j)[ok], the network run over canvas bands."""
    import torch

    step, p = net.stride, geo.pixels
    out = np.full(i.shape, np.nan, np.float32)
    ii, jj = i[ok], j[ok]
    if len(ii) == 0:
        return out
    ia, ib = int(ii.min()), int(ii.max()) + 1
    width = (int(jj.max()) - int(jj.min())) * step + p
    rows = max(1, (_BAND_PIXELS // width - p) // step + 1)  # lattice rows per band
    vals = np.empty(len(ii), np.float32)
    support = nodata_support(hm) if hm.nodata is not None and hm.nodata.any() else None
    for b0 in range(ia, ib, rows):
        b1 = min(ib, b0 + rows)
        sel = (ii >= b0) & (ii < b1)
        if not sel.any():
            continue
        j0, j1 = int(jj[sel].min()), int(jj[sel].max()) + 1
        h, w = (b1 - b0 - 1) * step + p, (j1 - j0 - 1) * step + p
        m = _canvas_matrix(hm, geo, yaw, b0 * step, j0 * step, anchor)
        x = torch.from_numpy(_canvas(heights, m, h, w))[None, None]
        with torch.no_grad():
            logits = net.dense_logits(x.contiguous(memory_format=torch.channels_last))
        band = logits.numpy()[ii[sel] - b0, jj[sel] - j0]
        if support is not None:
            top, left = (ii[sel] - b0) * step, (jj[sel] - j0) * step
            band[_window_touches_nodata(support, m, h, w, top, left, p)] = np.nan
        vals[sel] = band
    out[ok] = vals
    return out


# --------------------------------------------------------------------------- patches


def classify_poses(hm, predictor, geo, x, y, yaw, batch: int = _PATCH_BLOCK) -> np.ndarray:
    """Calibrated probabilities of the patches of poses (x, y, yaw), cut in blocks."""
    out = np.empty(len(x), np.float32)
    for b in range(0, len(x), batch):
        e = min(len(x), b + batch)
        patches, _ = cut(hm, x[b:e], y[b:e], np.full(e - b, yaw), geo)
        out[b:e] = predictor.predict(patches)
    return out


# --------------------------------------------------------------------------- both


def compute(
    hm: Heightmap,
    predictor,
    n_headings: int,
    stride_px: int,
    method: str = "auto",
    anchor: tuple[float, float] | None = None,
) -> TravMap:
    """The oriented map of `hm` by `predictor` (learn.predictor.Predictor).

    `method` "auto" runs one pass when the network has `dense_logits`, else patches.
    `anchor`: the one-pass lattice's origin (lattice_poses), for tiles of a bigger map."""

    geo = geometry_of(predictor)
    dense = hasattr(predictor.net, "dense_logits")
    if method == "auto":
        method = "one-pass" if dense else "patches"
    if method == "one-pass" and not dense:
        raise DataError(f"model '{predictor.name}' has no one-pass evaluation (dense_logits)")
    gx, gy = grid_xy(hm, stride_px)
    yaws = headings(n_headings)
    prob = np.full((n_headings, len(gy), len(gx)), np.nan, np.float32)
    t0 = time.perf_counter()
    if method == "one-pass":
        net = predictor.net.eval()
        # Heights relative to their mean: small float32 values (the first layer ignores
        # any constant, so this changes nothing but rounding).
        h = hm.heights.astype(np.float64)
        heights = np.ascontiguousarray(h - h.mean(), dtype=np.float32)
        step = net.stride
        anchor = hm.origin if anchor is None else anchor
        for k, yaw in enumerate(yaws):
            x, y, i, j = lattice_poses(hm, geo, yaw, stride_px, step, anchor)
            # No-data is checked on the canvas, once per canvas pixel (_one_pass_heading).
            ok = known(hm, x, y, yaw, geo, nodata=False).reshape(x.shape)
            logits = _one_pass_heading(net, heights, hm, geo, yaw, i, j, ok, anchor)
            prob[k] = predictor.calibrated(logits)
        offset = step * geo.resolution_m / math.sqrt(2)
    else:
        X, Y = np.meshgrid(gx, gy)
        for k, yaw in enumerate(yaws):
            ok = known(hm, X, Y, yaw, geo).reshape(X.shape)
            prob[k][ok] = classify_poses(hm, predictor, geo, X[ok], Y[ok], yaw)
        offset = 0.0
    seconds = time.perf_counter() - t0
    log.debug("%s: %d headings x %s grid in %.2f s", method, n_headings, prob.shape[1:], seconds)
    return TravMap(
        prob, yaws, stride_px, stride_px * hm.resolution, hm.origin, method, offset, seconds
    )
