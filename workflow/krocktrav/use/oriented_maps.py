"""The oriented-map files: one reader and one writer for every map over position and
heading (the network's traversability maps, the terrain-only and the simulator's own).

A folder holds `headings.npy` (K, ny, nx) float32 probabilities (NaN = unknown),
`min.npy` and `mean.npy` over headings, optionally `spread.npy` (K, ny, nx): the standard
deviation of an ensemble's probabilities, and `travmap.json`: headings_rad (2 pi k / K),
resolution_m (grid spacing), origin_m (world x, y of grid point (0, 0)), shape, unknown
fractions and whatever the maker adds (docs/formats.md, `travmap/<map>/`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import read_json, read_npy, write_json, write_npy

FILES = {"headings": "headings.npy", "min": "min.npy", "mean": "mean.npy"}
SPREAD = "spread.npy"  # an ensemble's spread beside the model's own probabilities
SIDECAR = "travmap.json"


@dataclass
class OrientedMaps:
    """Traversability probability per heading and grid point (NaN = unknown)."""

    probs: np.ndarray  # (K, ny, nx) float32
    headings_rad: np.ndarray  # (K,) 2 pi k / K
    xs: np.ndarray  # (nx,) world x of the grid's columns
    ys: np.ndarray  # (ny,) world y of the grid's rows
    info: dict = field(default_factory=dict)
    # (K, ny, nx) float32: the standard deviation of an ensemble's probabilities, or None.
    spread: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.probs = np.asarray(self.probs, dtype=np.float32)
        if self.spread is not None:
            self.spread = np.asarray(self.spread, dtype=np.float32)
            if self.spread.shape != self.probs.shape:
                raise DataError(
                    f"spread of shape {self.spread.shape} beside probabilities of shape "
                    f"{self.probs.shape}"
                )
        self.headings_rad = np.asarray(self.headings_rad, dtype=np.float64)
        self.xs, self.ys = np.asarray(self.xs, float), np.asarray(self.ys, float)
        k, ny, nx = self.probs.shape
        if (len(self.headings_rad), len(self.ys), len(self.xs)) != (k, ny, nx):
            raise DataError(
                f"oriented maps of shape {self.probs.shape} with {len(self.headings_rad)} "
                f"headings, {len(self.ys)} rows and {len(self.xs)} columns"
            )
        if not np.allclose(self.headings_rad, 2 * np.pi * np.arange(k) / k, atol=1e-6):
            raise DataError(f"headings must be 2 pi k / K, got {self.headings_rad.tolist()}")
        if nx < 2 or ny < 2:
            raise DataError(f"oriented maps need at least 2 x 2 grid points, got {ny} x {nx}")
        dx, dy = np.diff(self.xs), np.diff(self.ys)
        if not (np.allclose(dx, dx[0]) and np.allclose(dy, dx[0]) and dx[0] > 0):
            raise DataError("the grid must be uniform with the same spacing in x and y")

    @property
    def spacing_m(self) -> float:
        return float(self.xs[1] - self.xs[0])

    @property
    def minimum(self) -> np.ndarray:
        return self.probs.min(axis=0)

    def cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Nearest grid (row, col) of world points (may lie off the grid)."""
        d = self.spacing_m
        return (
            np.rint((np.asarray(y) - self.ys[0]) / d).astype(np.int64),
            np.rint((np.asarray(x) - self.xs[0]) / d).astype(np.int64),
        )

    def heading_index(self, yaw) -> np.ndarray:
        k = len(self.headings_rad)
        return np.rint(np.asarray(yaw) / (2 * np.pi / k)).astype(np.int64) % k


def load(npy: str | Path, sidecar: str | Path, with_spread: bool = False) -> OrientedMaps:
    """Read `headings.npy` and its `travmap.json` (the layout `save` writes); with
    `with_spread` also the spread beside them where the sidecar names one (a planner that
    does not use it needs no spread.npy among its inputs)."""
    probs = read_npy(npy)
    info = read_json(sidecar)
    spread = read_npy(Path(npy).parent / SPREAD) if with_spread and info.get("spread") else None
    try:
        k, ny, nx = probs.shape
        d, (x0, y0) = float(info["resolution_m"]), info["origin_m"]
        maps = OrientedMaps(
            probs,
            info["headings_rad"],
            x0 + d * np.arange(nx),
            y0 + d * np.arange(ny),
            info,
            spread,
        )
    except KeyError as e:
        raise DataError(f"{sidecar}: oriented-map sidecar has no {e}") from e
    except (ValueError, DataError) as e:
        raise DataError(f"{npy}: {e}") from e
    return maps


def save(maps: OrientedMaps, out_dir: str | Path, files: dict | None = None, **info) -> dict:
    """Write the arrays and the sidecar into `out_dir`; `info` adds keys to the sidecar
    (the maker's record), `files` names the folder's files there (default: the arrays).
    Returns the sidecar."""
    out = Path(out_dir)
    k, ny, nx = maps.probs.shape
    minimum, mean = maps.probs.min(axis=0), maps.probs.mean(axis=0)
    write_npy(out / FILES["headings"], maps.probs)
    write_npy(out / FILES["min"], minimum)
    write_npy(out / FILES["mean"], mean)
    if maps.spread is not None:
        write_npy(out / SPREAD, maps.spread)
    # The maps' own geometry wins over what the maker passes (the same keys, from them).
    sidecar = {
        **info,
        "shape": [k, ny, nx],
        "headings_rad": maps.headings_rad.tolist(),
        "headings_deg": np.degrees(maps.headings_rad).tolist(),
        "resolution_m": maps.spacing_m,
        "origin_m": [float(maps.xs[0]), float(maps.ys[0])],
        "unknown_fraction": {
            "headings": float(np.isnan(maps.probs).mean()),
            "min": float(np.isnan(minimum).mean()),
        },
        "files": files if files is not None else info.get("files", list(FILES.values())),
    }
    if maps.spread is not None:
        known = maps.spread[np.isfinite(maps.spread)]
        sidecar["spread"] = {
            **info.get("spread", {}),
            "file": SPREAD,
            "mean": float(known.mean()) if known.size else None,
            "max": float(known.max()) if known.size else None,
        }
    write_json(out / SIDECAR, sidecar)
    return sidecar


def load_dir(folder: str | Path, with_spread: bool = False) -> OrientedMaps:
    """The maps of a folder written by `save` (and their spread, `with_spread`)."""
    folder = Path(folder)
    return load(folder / FILES["headings"], folder / SIDECAR, with_spread)
