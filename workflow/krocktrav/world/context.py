"""What a terrain family function sees (`SpecContext`): the grid, its validated
parameters and seeded noise streams.

Its own module so that the families (`krocktrav.world.families`) and the imported-DEM
family (`krocktrav.world.dem`) both use it without importing each other.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class SpecContext:
    """What a family function sees: the grid, its validated parameters and seeded noise."""

    shape: tuple[int, int]  # (ny, nx)
    res: float
    params: dict[str, Any]
    seed: int
    spec_path: Path
    axes: dict[str, str] = field(default_factory=dict)  # ramp axis of each parameter
    extra: dict[str, Any] = field(default_factory=dict)  # what a family reads: spec, base
    # What a family returns beside the heights: records for the map's sidecar (an import's
    # source, a probe map's cells) and an imported DEM's no-data mask.
    meta: dict[str, Any] = field(default_factory=dict)
    nodata: np.ndarray | None = None

    def rng(self, purpose: str) -> np.random.Generator:
        # One stream per purpose: changing one component's parameters leaves the others.
        return np.random.default_rng([self.seed, zlib.crc32(purpose.encode())])

    def ramp(self, name: str, axis: str | None = None) -> np.ndarray | float:
        """The parameter as a number, or as a row/column ramping from lo to hi."""
        v = self.params[name]
        if not isinstance(v, list):
            return float(v)
        axis = axis or self.axes[name]
        ny, nx = self.shape
        if axis == "x":
            return np.linspace(v[0], v[1], nx, dtype=np.float32)[None, :]
        return np.linspace(v[0], v[1], ny, dtype=np.float32)[:, None]

    def t(self, axis: str) -> np.ndarray:
        """0 -> 1 along an axis, broadcastable to the grid."""
        ny, nx = self.shape
        if axis == "x":
            return np.linspace(0, 1, nx, dtype=np.float32)[None, :]
        return np.linspace(0, 1, ny, dtype=np.float32)[:, None]
