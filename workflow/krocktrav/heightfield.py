"""Put a Heightmap into PyBullet so that the simulator sees exactly the array.

PyBullet centres a heightfield on its origin in x and y and puts the middle of the
height range at z = 0 (see docs/formats.md); we undo both so world (x, y, z) matches
``Heightmap`` coordinates.
"""

from __future__ import annotations

import numpy as np

from .heightmap import Heightmap

# Heightfields over this many samples are silently corrupted by PyBullet 3.2.7.
MAX_SAMPLES = 2_097_152


def add_heightfield(client, hm: Heightmap, lateral_friction: float = 1.0) -> int:
    """Create the terrain body in `client`; returns its body id."""
    ny, nx = hm.heights.shape
    if nx * ny > MAX_SAMPLES:
        raise ValueError(
            f"heightmap of {ny}x{nx} = {nx * ny} samples is over PyBullet's limit of "
            f"{MAX_SAMPLES} samples (heights would be silently corrupted)"
        )
    h = hm.heights
    hmin, hmax = float(h.min()), float(h.max())
    shape = client.createCollisionShape(
        client.GEOM_HEIGHTFIELD,
        meshScale=[hm.resolution, hm.resolution, 1.0],
        # PyBullet reads the data x-fastest: row j (y) by column i (x).
        heightfieldData=h.astype(np.float64).ravel(order="C").tolist(),
        numHeightfieldRows=nx,
        numHeightfieldColumns=ny,
    )
    cx, cy = hm.centre
    body = client.createMultiBody(0, shape, basePosition=[cx, cy, (hmin + hmax) / 2])
    client.changeDynamics(body, -1, lateralFriction=lateral_friction)
    return body
