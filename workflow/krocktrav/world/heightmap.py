"""The one terrain array type shared by the maps, the simulator and the patch cutter.

Heights are float32 metres in an array indexed ``heights[row, col]`` where the row
runs along +y and the column along +x. Sample (row j, col i) sits at world
``x = origin[0] + i * resolution``, ``y = origin[1] + j * resolution``.
Each map carries its own size, resolution and origin; nothing assumes a square map.
An imported DEM may have no-data cells: `nodata` (bool, same shape) marks them; their
heights are filled for the simulator (world.dem.fill_nodata) and masked everywhere else.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import read_json, read_npy, write_json, write_npy

# Generation refuses maps above this many samples (about 1.6 GB of float32 scratch space).
MAX_GENERATED_SAMPLES = 50_000_000


@dataclass
class Heightmap:
    heights: np.ndarray  # float32 metres, shape (ny, nx)
    resolution: float  # metres per pixel
    origin: tuple[float, float] = (0.0, 0.0)  # world (x, y) of sample [0, 0]
    meta: dict[str, Any] = field(default_factory=dict)
    nodata: np.ndarray | None = None  # bool (ny, nx): no-data cells (heights filled), or None

    def __post_init__(self) -> None:
        self.heights = np.asarray(self.heights, dtype=np.float32)
        if self.heights.ndim != 2 or min(self.heights.shape) < 2:
            raise DataError(
                f"heights must be a 2-D array of at least 2x2, got {self.heights.shape}"
            )
        if not np.isfinite(self.heights).all():
            raise DataError("heights contain NaN or infinite values")
        if not (self.resolution > 0):
            raise DataError(f"resolution must be > 0 m/px, got {self.resolution}")
        self.resolution = float(self.resolution)
        self.origin = (float(self.origin[0]), float(self.origin[1]))
        if self.nodata is not None:
            self.nodata = np.asarray(self.nodata, dtype=bool)
            if self.nodata.shape != self.heights.shape:
                raise DataError(f"no-data mask {self.nodata.shape} != heights {self.heights.shape}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape

    @property
    def size_m(self) -> tuple[float, float]:
        """Extent (x, y) in metres between the first and last sample."""
        ny, nx = self.heights.shape
        return ((nx - 1) * self.resolution, (ny - 1) * self.resolution)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the sample centres."""
        sx, sy = self.size_m
        return (self.origin[0], self.origin[0] + sx, self.origin[1], self.origin[1] + sy)

    @property
    def centre(self) -> tuple[float, float]:
        xmin, xmax, ymin, ymax = self.bounds
        return ((xmin + xmax) / 2, (ymin + ymax) / 2)

    def to_pixel(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """World metres to fractional (col, row) pixel coordinates."""
        return (
            (np.asarray(x) - self.origin[0]) / self.resolution,
            (np.asarray(y) - self.origin[1]) / self.resolution,
        )

    def height_at(self, x, y) -> np.ndarray:
        """Bilinear height at world points (clamped to the map's edge)."""
        c, r = self.to_pixel(x, y)
        ny, nx = self.heights.shape
        c = np.clip(c, 0, nx - 1)
        r = np.clip(r, 0, ny - 1)
        c0 = np.minimum(np.floor(c).astype(np.int64), nx - 2)
        r0 = np.minimum(np.floor(r).astype(np.int64), ny - 2)
        fc, fr = c - c0, r - r0
        h = self.heights
        top = h[r0, c0] * (1 - fc) + h[r0, c0 + 1] * fc
        bottom = h[r0 + 1, c0] * (1 - fc) + h[r0 + 1, c0 + 1] * fc
        return top * (1 - fr) + bottom * fr

    def distance_to_edge(self, x, y) -> np.ndarray:
        xmin, xmax, ymin, ymax = self.bounds
        x, y = np.asarray(x), np.asarray(y)
        return np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y])

    def clear_of_nodata(self, radius_m: float) -> np.ndarray | None:
        """Cells at least `radius_m` from every no-data cell (None when the map has none)."""
        if self.nodata is None or not self.nodata.any():
            return None
        import cv2

        d = cv2.distanceTransform(
            (~self.nodata).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE
        )
        return d * self.resolution >= radius_m

    # Files: <name>.npy holds the heights, <name>.json the resolution, origin and meta,
    # <name>.nodata.npy the no-data mask (bool; all False for a procedural map).
    def save(self, npy_path: str | os.PathLike) -> None:
        npy_path = Path(npy_path)
        write_npy(npy_path, self.heights)
        mask = self.nodata if self.nodata is not None else np.zeros(self.shape, bool)
        write_npy(nodata_file(npy_path), mask)
        write_json(sidecar(npy_path), self.describe())

    def describe(self) -> dict[str, Any]:
        ny, nx = self.heights.shape
        return {
            "shape": [ny, nx],
            "resolution_m": self.resolution,
            "origin_m": list(self.origin),
            "size_m": list(self.size_m),
            "min_m": float(self.heights.min()),
            "max_m": float(self.heights.max()),
            "nodata_cells": int(self.nodata.sum()) if self.nodata is not None else 0,
            "meta": self.meta,
        }

    @classmethod
    def load(
        cls, npy_path: str | os.PathLike, mmap: bool = False, nodata: bool = False
    ) -> Heightmap:
        """The saved map; with `nodata` also its mask (<name>.nodata.npy; a rule that asks
        for it declares the file). A map saved without a mask has none."""
        npy_path = Path(npy_path)
        if not npy_path.exists():
            raise MissingFileError(f"heightmap {npy_path} does not exist")
        info = read_json(sidecar(npy_path))
        heights = read_npy(npy_path, mmap=mmap)
        mask = None
        if nodata and nodata_file(npy_path).exists():
            mask = read_npy(nodata_file(npy_path))
        try:
            if list(heights.shape) != info["shape"]:
                raise DataError(f"shape {heights.shape} != {info['shape']} in its .json")
            return cls(
                heights, info["resolution_m"], tuple(info["origin_m"]), info.get("meta", {}), mask
            )
        except KeyError as e:
            raise DataError(f"{sidecar(npy_path)}: sidecar has no {e}") from e
        except DataError as e:
            raise DataError(f"{npy_path}: {e}") from e


def sidecar(npy_path: str | os.PathLike) -> Path:
    return Path(npy_path).with_suffix(".json")


def nodata_file(npy_path: str | os.PathLike) -> Path:
    return Path(npy_path).with_suffix(".nodata.npy")
