"""The patch's extent and layout: how far it reaches behind, ahead and to the sides.

Sized from the body's measured footprint (calibration.json), the calibrated advancement
over the window and the body's reach on the training maps' terrain (footprint.json);
docs/patches.md, Geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from krocktrav.errors import DataError


@dataclass(frozen=True)
class PatchGeometry:
    resolution_m: float
    behind_m: float  # whole pixels: behind_px * resolution_m
    ahead_m: float  # whole pixels: ahead_px * resolution_m
    pixels: int  # patches are pixels x pixels, pixels = behind_px + ahead_px + 1 (odd)
    required_behind_m: float = 0.0  # before rounding up to whole pixels
    required_ahead_m: float = 0.0

    @property
    def pose_col(self) -> int:
        return int(round(self.behind_m / self.resolution_m))

    @property
    def pose_row(self) -> int:
        return (self.pixels - 1) // 2

    @property
    def half_width_m(self) -> float:
        """Lateral reach on either side of the heading line."""
        return (self.pixels - 1) / 2 * self.resolution_m

    def offsets(self) -> tuple[np.ndarray, np.ndarray]:
        """Forward (s) and leftward (l) offsets in metres of every pixel, shape (pixels, pixels)."""
        n, res = self.pixels, self.resolution_m
        forward = -self.behind_m + np.arange(n) * res
        left = self.half_width_m - np.arange(n) * res
        return np.meshgrid(forward, left)  # S[r, c] = forward[c], L[r, c] = left[r]


def geometry(
    footprint: dict, calibration: dict, resolution_m: float, terrain: dict | None = None
) -> PatchGeometry:
    """Patch extent from the body's measured footprint and the calibrated reach.

    behind = the body's reach behind the pose over a gait cycle (every link); ahead = its
    reach ahead + the calibrated maximum flat-ground advancement over the window; each
    raised to `terrain`'s (footprint.json, data.footprint: a quantile of the reach over
    the window on the training maps) where that is farther. Each side is rounded up to
    whole pixels, one more ahead if needed for an odd side (the heading line is the middle
    row), then a pixel on both sides at a time until the half width covers the body's
    lateral reach.
    """
    behind = footprint["behind_m"]
    ahead = footprint["ahead_m"] + calibration["max_advancement_m"]
    side = max(footprint.get("left_m", 0.0), footprint.get("right_m", 0.0))
    if terrain is not None and terrain.get("quantile") is not None:
        behind = max(behind, terrain["behind_m"])
        ahead = max(ahead, terrain["ahead_m"])
        side = max(side, terrain["side_m"])
    if not (behind > 0 and ahead > 0 and resolution_m > 0):
        raise DataError(
            f"patch geometry: behind {behind} m, ahead {ahead} m and resolution "
            f"{resolution_m} m must be > 0 (footprint {footprint}, calibration "
            f"max advancement {calibration['max_advancement_m']} m)"
        )
    behind_px = math.ceil(behind / resolution_m - 1e-9)
    ahead_px = math.ceil(ahead / resolution_m - 1e-9)
    ahead_px += (behind_px + ahead_px) % 2
    grow = max(0, math.ceil(side / resolution_m - 1e-9) - (behind_px + ahead_px) // 2)
    behind_px, ahead_px = behind_px + grow, ahead_px + grow
    return PatchGeometry(
        resolution_m,
        behind_px * resolution_m,
        ahead_px * resolution_m,
        behind_px + ahead_px + 1,
        behind,
        ahead,
    )
