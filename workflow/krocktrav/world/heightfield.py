"""Put a Heightmap into PyBullet so that the simulator sees exactly the array.

PyBullet centres a heightfield on its origin in x and y and puts the middle of the
height range at z = 0 (tests/test_heightfield.py pins both); we undo both so world
(x, y, z) matches ``Heightmap`` coordinates: at every sample, world z equals the array.
Between samples Bullet splits each cell into two triangles along the diagonal from
(i+1, j) to (i, j+1); :func:`surface_height` gives that surface, which is what a ray or a
foot meets (bilinear interpolation differs from it by up to a quarter of the cell's twist).

PyBullet 3.2.7 silently corrupts heightfields of more than 2,097,152 samples, so larger
maps are split into tiles, each its own static body. Neighbouring tiles share their
boundary rows and columns and overlap by one more cell: a ray exactly on a tile's edge
misses that tile (as on the map's outer edge), so every seam lies strictly inside one of
the two tiles. In the overlap both tiles hold the same triangles: the union is the same
surface.
"""

from __future__ import annotations

import math

import numpy as np

from krocktrav.errors import DataError
from krocktrav.world.heightmap import Heightmap

# Heightfields over this many samples are silently corrupted by PyBullet 3.2.7.
MAX_SAMPLES = 2_097_152


def tile_ranges(
    shape: tuple[int, int], max_samples: int = MAX_SAMPLES
) -> list[tuple[slice, slice]]:
    """(rows, cols) slices of the fewest near-square tiles of at most `max_samples` each.

    Neighbouring tiles share two rows or columns (one overlapping cell), so each seam lies
    strictly inside one of them.
    """
    if max_samples > MAX_SAMPLES:
        raise DataError(f"max_samples {max_samples} is over PyBullet's limit {MAX_SAMPLES}")
    ny, nx = shape
    best: tuple[int, float, int, int] | None = None
    # A few dozen tile counts at most: this loop is over tilings, not pixels.
    for ty in range(1, ny):
        for tx in range(1, nx):
            h = math.ceil((ny - 1) / ty) + 1 + (ty > 1)
            w = math.ceil((nx - 1) / tx) + 1 + (tx > 1)
            if h * w <= max_samples:
                cand = (tx * ty, abs(math.log(h / w)), ty, tx)
                best = cand if best is None or cand < best else best
                break  # more columns only adds tiles for this ty
        if best is not None and ty > best[0]:
            break
    if best is None:
        raise DataError(f"cannot tile {ny}x{nx} into tiles of {max_samples} samples")
    _, _, ty, tx = best

    def cuts(n: int, k: int) -> list[int]:
        return [round(i * (n - 1) / k) for i in range(k + 1)]

    ry, rx = cuts(ny, ty), cuts(nx, tx)
    return [
        (slice(ry[a], min(ry[a + 1] + 2, ny)), slice(rx[b], min(rx[b + 1] + 2, nx)))
        for a in range(ty)
        for b in range(tx)
    ]


def _add_one(
    client, h: np.ndarray, res: float, x0: float, y0: float, lateral_friction: float
) -> int:
    ny, nx = h.shape
    if nx * ny > MAX_SAMPLES:  # never hand PyBullet a grid it would corrupt
        raise DataError(
            f"heightfield tile of {ny}x{nx} = {nx * ny} samples is over "
            f"PyBullet's limit of {MAX_SAMPLES} samples"
        )
    hmin, hmax = float(h.min()), float(h.max())
    shape = client.createCollisionShape(
        client.GEOM_HEIGHTFIELD,
        meshScale=[res, res, 1.0],
        # PyBullet reads the data x-fastest: row j (y) by column i (x).
        heightfieldData=h.astype(np.float64).ravel(order="C").tolist(),
        numHeightfieldRows=nx,
        numHeightfieldColumns=ny,
    )
    # The shape is centred in x and y and on the middle of its height range in z.
    cx, cy = x0 + (nx - 1) * res / 2, y0 + (ny - 1) * res / 2
    # A tiny invisible visual shape: by default createMultiBody converts every triangle
    # into a TinyRenderer mesh (about 1 s for 501 x 501 samples), never drawn here.
    visual = client.createVisualShape(client.GEOM_SPHERE, radius=0.001, rgbaColor=[0, 0, 0, 0])
    body = client.createMultiBody(0, shape, visual, basePosition=[cx, cy, (hmin + hmax) / 2])
    client.changeDynamics(body, -1, lateralFriction=lateral_friction)
    return body


def add_heightfield_tiles(
    client, hm: Heightmap, lateral_friction: float = 1.0, max_samples: int = MAX_SAMPLES
) -> list[int]:
    """Create the terrain in `client` as one or more heightfield bodies; returns their ids.

    One body when the map has at most `max_samples` samples, else tiles sharing their
    boundary rows and columns (`max_samples` may be lowered, never raised above the limit).
    """
    ids = []
    for rows, cols in tile_ranges(hm.heights.shape, max_samples):
        x0 = hm.origin[0] + cols.start * hm.resolution
        y0 = hm.origin[1] + rows.start * hm.resolution
        ids.append(
            _add_one(client, hm.heights[rows, cols], hm.resolution, x0, y0, lateral_friction)
        )
    return ids


def add_heightfield(client, hm: Heightmap, lateral_friction: float = 1.0) -> int:
    """Create the terrain body in `client`; returns the body id of its first (or only) tile.

    Maps over PyBullet's 2,097,152-sample limit become several bodies with consecutive
    ids starting at the one returned; use :func:`add_heightfield_tiles` to get them all.
    """
    return add_heightfield_tiles(client, hm, lateral_friction)[0]


def surface_height(hm: Heightmap, x, y) -> np.ndarray:
    """Height of the surface Bullet builds from `hm` at world points (inside the map).

    Piecewise linear on the triangles (i, j), (i+1, j), (i, j+1) and (i+1, j), (i+1, j+1),
    (i, j+1): equal to the array at every sample.
    """
    c, r = hm.to_pixel(x, y)
    ny, nx = hm.heights.shape
    c = np.clip(np.asarray(c, np.float64), 0, nx - 1)
    r = np.clip(np.asarray(r, np.float64), 0, ny - 1)
    i = np.minimum(np.floor(c).astype(np.int64), nx - 2)
    j = np.minimum(np.floor(r).astype(np.int64), ny - 2)
    fx, fy = c - i, r - j
    h = hm.heights.astype(np.float64)
    h00, h10, h01, h11 = h[j, i], h[j, i + 1], h[j + 1, i], h[j + 1, i + 1]
    lower = h00 + fx * (h10 - h00) + fy * (h01 - h00)
    upper = h11 + (1 - fx) * (h01 - h11) + (1 - fy) * (h10 - h11)
    return np.where(fx + fy <= 1, lower, upper)
