"""Oriented traversability maps: the model's calibrated probability over (x, y, heading).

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

import hashlib
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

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
from krocktrav.files import read_json, write_json
from krocktrav.use import oriented_maps
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)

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
            prob[k] = 1.0 / (1.0 + np.exp(-logits / predictor.temperature))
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


# --------------------------------------------------------------------------- tiles

# Map samples per tile side: a tile's heights, canvases and values stay in a few hundred
# MB whatever the map's size (the network's bands are bounded by _BAND_PIXELS).
TILE_PX = 2000


def reach_m(geo: PatchGeometry) -> float:
    """How far from its pose a patch reaches: the farthest patch corner."""
    p = geo.pixels - 1
    corners = [(r, c) for r in (0, p) for c in (0, p)]
    far = max(math.hypot(r - geo.pose_row, c - geo.pose_col) for r, c in corners)
    return geo.resolution_m * far


def tiles(
    hm: Heightmap,
    predictor,
    n_headings: int,
    stride_px: int,
    method: str = "auto",
    tile_px: int = TILE_PX,
):
    """The oriented map of `hm` tile by tile: yields (grid row, grid column, values
    (K, h, w)) of blocks that together cover the grid once, with a progress line per tile.

    Each tile is computed on a crop of the map grown by the patch's reach (and the
    one-pass pose offset), its lattice anchored at the map's origin: its values are those
    of `compute` on the whole map (up to float rounding)."""
    geo = geometry_of(predictor)
    s = stride_px
    per = max(1, tile_px // s)  # grid points per tile side
    margin = math.ceil((reach_m(geo) + 4 * geo.resolution_m) / hm.resolution) + 2
    if hasattr(predictor.net, "dense_logits") and method != "patches":
        margin += math.ceil(predictor.net.stride * geo.resolution_m / hm.resolution)
    gx, gy = grid_xy(hm, s)
    ny, nx = hm.shape
    starts = [(a, b) for a in range(0, len(gy), per) for b in range(0, len(gx), per)]
    t0 = time.perf_counter()
    for n, (gi0, gj0) in enumerate(starts, start=1):
        gi1, gj1 = min(len(gy), gi0 + per), min(len(gx), gj0 + per)
        # Crop start on a grid sample, so that the crop's grid is the map's grid.
        r0 = max(0, (gi0 * s - margin) // s * s)
        c0 = max(0, (gj0 * s - margin) // s * s)
        r1 = min(ny, (gi1 - 1) * s + margin + 1)
        c1 = min(nx, (gj1 - 1) * s + margin + 1)
        crop = Heightmap(
            hm.heights[r0:r1, c0:c1],
            hm.resolution,
            (hm.origin[0] + c0 * hm.resolution, hm.origin[1] + r0 * hm.resolution),
            nodata=None if hm.nodata is None else hm.nodata[r0:r1, c0:c1],
        )
        tm = compute(crop, predictor, n_headings, s, method, anchor=hm.origin)
        a, b = gi0 - r0 // s, gj0 - c0 // s
        yield gi0, gj0, tm.probability[:, a : a + gi1 - gi0, b : b + gj1 - gj0], tm
        done = time.perf_counter() - t0
        if len(starts) > 1:
            log.info(
                "tile %d/%d (%.0f%%): %.0f s elapsed, about %.0f s left",
                n,
                len(starts),
                100 * n / len(starts),
                done,
                done / n * (len(starts) - n),
            )


def compute_tiled(
    hm: Heightmap,
    predictor,
    n_headings: int,
    stride_px: int,
    method: str = "auto",
    tile_px: int = TILE_PX,
) -> TravMap:
    """`compute` through `tiles`: the same map, assembled in memory."""
    gx, gy = grid_xy(hm, stride_px)
    prob = np.full((n_headings, len(gy), len(gx)), np.nan, np.float32)
    t0, last = time.perf_counter(), None
    for gi, gj, block, tile in tiles(hm, predictor, n_headings, stride_px, method, tile_px):
        prob[:, gi : gi + block.shape[1], gj : gj + block.shape[2]] = block
        last = tile
    return TravMap(
        prob,
        last.headings_rad,
        stride_px,
        stride_px * hm.resolution,
        hm.origin,
        last.method,
        last.pose_offset_max_m,
        time.perf_counter() - t0,
    )


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


FILES = {
    **oriented_maps.FILES,  # headings.npy, min.npy, mean.npy
    "min_png": "min.png",
    "headings_png": "headings.png",
    "view3d_png": "view3d.png",
}
# A GeoTIFF DEM's map: one GeoTIFF instead of the arrays.
GEOTIFF_FILES = {"geotiff": "travmap.tif"} | {k: v for k, v in FILES.items() if k.endswith("_png")}
# Pictures of a big map are drawn from a decimated copy of at most this many grid points
# a side (a 10,000-sample hillshade would take GBs and show nothing more).
_PREVIEW_SIDE = 800


def _every(hm: Heightmap, f: int) -> Heightmap:
    """Every f-th map sample (and its no-data), for the pictures of a big map."""
    return Heightmap(
        hm.heights[::f, ::f],
        hm.resolution * f,
        hm.origin,
        nodata=None if hm.nodata is None else hm.nodata[::f, ::f],
    )


def _preview(hm: Heightmap, tm: TravMap) -> tuple[Heightmap, TravMap]:
    """Decimated map and values for the pictures: the kept map samples are the kept grid
    points', so the pictures line up."""
    ny, nx = tm.probability.shape[1:]
    q = max(1, -(-max(ny, nx) // _PREVIEW_SIDE))
    if q == 1:
        return hm, tm
    small = _every(hm, q * tm.stride_px)
    sub = TravMap(
        np.ascontiguousarray(tm.probability[:, ::q, ::q]),
        tm.headings_rad,
        1,
        tm.resolution_m * q,
        tm.origin_m,
        tm.method,
        tm.pose_offset_max_m,
        tm.seconds,
    )
    return small, sub


def default_out_dir(heightmap_path: str) -> str:
    """<heightmap name>_travmap, in the current folder."""
    return f"{Path(heightmap_path).stem}_travmap"


def run(
    heightmap_path: str,
    model_path: str | None,
    out_dir: str | None,
    n_headings: int | None = None,
    stride_px: int | None = None,
    geometry_json: str | None = None,
    run_info_json: str | None = None,
    method: str = "auto",
    threads: int = 2,
    tile_px: int = TILE_PX,
) -> dict:
    """Write the oriented map of one heightmap by one model file into `out_dir`
    (docs/formats.md): the arrays (or, for a GeoTIFF DEM, one GeoTIFF), travmap.json and
    the pictures.

    `model_path` None: the model shipped with the package (krocktrav.models). `out_dir`
    None: <heightmap name>_travmap in the current folder. `geometry_json` (a
    patches/<map>/geometry.json or dataset/geometry.json) is the patch geometry the study
    cut for this map; a model of another geometry (patch resolution or calibration) is
    refused. `run_info_json` (selected.json or a point's metrics.json) gives the model's
    MLflow run id for the record. `n_headings` and `stride_px` None: the config's
    defaults (travmap.headings, travmap.stride_px)."""
    import torch

    from krocktrav import config
    from krocktrav import models as shipped
    from krocktrav.learn import predictor
    from krocktrav.use import geotiff, travmap_figures

    torch.set_num_threads(threads)
    n_headings = config.default("travmap", "headings") if n_headings is None else n_headings
    stride_px = config.default("travmap", "stride_px") if stride_px is None else stride_px
    if model_path is None:
        model_path = str(shipped.default_model())
    out_dir = out_dir or default_out_dir(heightmap_path)
    pred = predictor.load(model_path)
    geo = geometry_of(pred, model_path)
    if geometry_json is not None:
        try:
            pred.check_geometry(read_json(geometry_json), geometry_json)
        except DataError as e:
            raise DataError(f"{model_path}: {e}") from e
    as_geotiff = geotiff.is_geotiff(heightmap_path)
    if as_geotiff:
        hm, ref = geotiff.read_dem(heightmap_path, geo.resolution_m)
    else:
        hm, ref = Heightmap.load(heightmap_path, nodata=True), None
    check_fits(hm, geo, heightmap_path)
    out = Path(out_dir)
    gx, gy = grid_xy(hm, stride_px)
    files = GEOTIFF_FILES if as_geotiff else FILES
    if as_geotiff:
        # Streamed: each tile goes to the GeoTIFF; only the minimum (for its unknown
        # fraction) and a decimated copy (for the pictures) stay whole.
        minimum = np.full((len(gy), len(gx)), np.nan, np.float32)
        q = max(1, -(-max(len(gx), len(gy)) // _PREVIEW_SIDE))
        kept = np.full((n_headings, -(-len(gy) // q), -(-len(gx) // q)), np.nan, np.float32)
        t0, unknown_count = time.perf_counter(), 0
        with geotiff.MapWriter(
            out / files["geotiff"], ref, stride_px, headings(n_headings), (len(gy), len(gx))
        ) as w:
            for gi, gj, block, tile in tiles(hm, pred, n_headings, stride_px, method, tile_px):
                w.write(gi, gj, block)
                last = tile
                unknown_count += int(np.isnan(block).sum())
                h_, w_ = block.shape[1:]
                minimum[gi : gi + h_, gj : gj + w_] = block.min(axis=0)
                # Tiles start on multiples of q only by chance: pick the kept points.
                rows = np.arange(-(-gi // q) * q, gi + h_, q)
                cols = np.arange(-(-gj // q) * q, gj + w_, q)
                kept[:, (rows // q)[:, None], (cols // q)[None, :]] = block[
                    :, (rows - gi)[:, None], (cols - gj)[None, :]
                ]
        # The pictures: every q-th grid point, on the map samples under them.
        f = q * stride_px
        pic_hm = _every(hm, f)
        tm = pic_tm = TravMap(
            kept,
            last.headings_rad,
            1,
            f * hm.resolution,
            hm.origin,
            last.method,
            last.pose_offset_max_m,
            time.perf_counter() - t0,
        )
        unknown = {
            "headings": unknown_count / (n_headings * minimum.size),
            "min": float(np.isnan(minimum).mean()),
        }
        shape = [n_headings, len(gy), len(gx)]
    else:
        tm = compute_tiled(hm, pred, n_headings, stride_px, method, tile_px)
        pic_hm, pic_tm = _preview(hm, tm)
        unknown = {
            "headings": float(np.isnan(tm.probability).mean()),
            "min": float(np.isnan(tm.minimum).mean()),
        }
        shape = list(tm.probability.shape)
    run_info = read_json(run_info_json) if run_info_json else {}
    name = Path(heightmap_path).stem
    nodata = hm.nodata
    info = {
        "map": name,
        "value": "calibrated probability that the robot advances more than the model's "
        "threshold over its window from this pose; NaN = unknown (patch off the map or "
        "touching no-data)",
        "shape": shape,
        "headings_rad": headings(n_headings).tolist(),
        "headings_deg": np.degrees(headings(n_headings)).tolist(),
        "stride_px": stride_px,
        "resolution_m": stride_px * hm.resolution,
        "origin_m": list(hm.origin),
        "heightmap": {
            "shape": list(hm.shape),
            "resolution_m": hm.resolution,
            "origin_m": list(hm.origin),
            "nodata_cells": int(nodata.sum()) if nodata is not None else 0,
        },
        "method": tm.method,
        "pose_offset_max_m": tm.pose_offset_max_m,
        "unknown_fraction": unknown,
        "model": {
            "file": str(model_path),
            "sha256": sha256(model_path),
            "name": pred.name,
            "temperature": pred.temperature,
            "run_id": run_info.get("run_id"),
            "geometry": pred.geometry,
        },
        "seconds": tm.seconds,
        "files": files,
    }
    if as_geotiff:
        info["geotiff"] = {
            "crs": ref.crs.to_string(),
            "transform": list(ref.grid_transform(stride_px, len(gy)))[:6],
            "bands": geotiff.band_names(np.degrees(headings(n_headings))),
            "nodata": "NaN",
            "source": ref.source,
        }
    travmap_figures.draw_all(pic_hm, pic_tm, name, out, files)
    if as_geotiff:
        write_json(out / oriented_maps.SIDECAR, info)
    else:  # the arrays and the sidecar through the one writer of the oriented-map files
        ny, nx = tm.probability.shape[1:]
        d = tm.resolution_m
        maps = oriented_maps.OrientedMaps(
            tm.probability,
            tm.headings_rad,
            tm.origin_m[0] + d * np.arange(nx),
            tm.origin_m[1] + d * np.arange(ny),
        )
        oriented_maps.save(maps, out, **info)
    log.info("travmap %s: %s, unknown %s -> %s", name, tm.method, unknown, out)
    return info
