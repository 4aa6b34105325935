"""Oriented traversability maps of a big map, tile by tile, so that memory stays bounded
whatever the map's size.

Each tile is computed (travmap_compute.compute) on a crop of the map grown by the patch's
reach, its one-pass lattice anchored at the whole map's origin, so that its values are
those of the whole map (`tiles`). `compute_tiled` assembles the tiles in memory;
use.travmap.run streams them into a GeoTIFF instead.
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np

from krocktrav.data.patches import PatchGeometry
from krocktrav.use.travmap_compute import TravMap, compute, geometry_of, grid_xy
from krocktrav.world.heightmap import Heightmap

# Logged as use.travmap, the module that runs them: the log lines read as before.
log = logging.getLogger("krocktrav.use.travmap")

# Map samples per tile side: a tile's heights, canvases and values stay in a few hundred
# MB whatever the map's size (the network's bands are bounded by travmap_compute._BAND_PIXELS).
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
