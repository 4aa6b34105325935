"""Procedural and imported terrains from the YAML specs in ``maps/``.

A spec names a generator family, its parameters, a seed, the size in metres and the
resolution in m/px. A spec may list several ``height_scales``; each becomes its own map
named ``<stem>_x<scale>``. Heights are float32 metres, deterministic per seed.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from .heightmap import Heightmap


class SpecError(ValueError):
    """A map spec is wrong; the message names the file and the field."""


@dataclass(frozen=True)
class MapEntry:
    name: str
    spec_path: Path
    height_scale: float


def _smooth_noise(rng: np.random.Generator, shape: tuple[int, int], period_px: float) -> np.ndarray:
    """Smooth noise in [-1, 1] with features of about `period_px` pixels."""
    ny, nx = shape
    gy, gx = max(2, int(np.ceil(ny / period_px)) + 2), max(2, int(np.ceil(nx / period_px)) + 2)
    coarse = rng.uniform(-1.0, 1.0, size=(gy, gx)).astype(np.float32)
    fine = cv2.resize(coarse, (int((gx - 1) * period_px) + 1, int((gy - 1) * period_px) + 1),
                      interpolation=cv2.INTER_CUBIC)
    return np.clip(fine[:ny, :nx], -1.0, 1.0)


def _ramp_x(shape: tuple[int, int], lo: float, hi: float) -> np.ndarray:
    """A factor that ramps from `lo` to `hi` along +x, so each map holds easy and hard ground."""
    return np.linspace(lo, hi, shape[1], dtype=np.float32)[None, :]


def _flat(rng, shape, res, p):
    return np.full(shape, float(p.get("height_m", 0.0)), np.float32)


def _bumps(rng, shape, res, p):
    noise = _smooth_noise(rng, shape, float(p.get("period_m", 1.0)) / res)
    return noise * float(p.get("height_m", 0.1)) * _ramp_x(shape, p.get("ramp_from", 0.2), 1.0)


def _steps(rng, shape, res, p):
    noise = _smooth_noise(rng, shape, float(p.get("period_m", 2.0)) / res)
    levels = int(p.get("levels", 4))
    terraces = np.round(noise * levels) / levels
    return terraces * float(p.get("height_m", 0.1)) * _ramp_x(shape, p.get("ramp_from", 0.2), 1.0)


FAMILIES: dict[str, Callable[..., np.ndarray]] = {
    "flat": _flat,
    "bumps": _bumps,
    "steps": _steps,
}

_REQUIRED = {"family": str, "size_m": list, "resolution_m": (int, float), "seed": int}


def load_spec(spec_path: str | os.PathLike) -> dict[str, Any]:
    spec_path = Path(spec_path)
    if not spec_path.exists():
        raise SpecError(f"{spec_path}: map spec does not exist")
    try:
        spec = yaml.safe_load(spec_path.read_text())
    except yaml.YAMLError as e:
        raise SpecError(f"{spec_path}: not valid YAML: {e}") from e
    if not isinstance(spec, dict):
        raise SpecError(f"{spec_path}: expected a mapping of fields, got {type(spec).__name__}")
    for key, typ in _REQUIRED.items():
        if key not in spec:
            raise SpecError(f"{spec_path}: missing field '{key}'")
        if not isinstance(spec[key], typ) or isinstance(spec[key], bool):
            raise SpecError(f"{spec_path}: field '{key}' has the wrong type ({spec[key]!r})")
    if spec["family"] not in FAMILIES:
        raise SpecError(
            f"{spec_path}: field 'family' is '{spec['family']}', expected one of {sorted(FAMILIES)}"
        )
    size = spec["size_m"]
    if len(size) != 2 or not all(isinstance(s, (int, float)) and s > 0 for s in size):
        raise SpecError(f"{spec_path}: field 'size_m' must be two positive numbers [x, y], got {size}")
    if not spec["resolution_m"] > 0:
        raise SpecError(f"{spec_path}: field 'resolution_m' must be > 0, got {spec['resolution_m']}")
    scales = spec.get("height_scales", [1.0])
    if not isinstance(scales, list) or not scales or not all(
        isinstance(s, (int, float)) and s > 0 for s in scales
    ):
        raise SpecError(f"{spec_path}: field 'height_scales' must be a list of positive numbers")
    if not isinstance(spec.get("params", {}), dict):
        raise SpecError(f"{spec_path}: field 'params' must be a mapping")
    return spec


def catalog(maps_dir: str | os.PathLike) -> dict[str, MapEntry]:
    """Every map the specs under `maps_dir` define, by name."""
    entries: dict[str, MapEntry] = {}
    for spec_path in sorted(Path(maps_dir).rglob("*.yaml")):
        spec = load_spec(spec_path)
        scales = spec.get("height_scales", [1.0])
        for scale in scales:
            name = spec_path.stem if len(scales) == 1 else f"{spec_path.stem}_x{scale:g}"
            if name in entries:
                raise SpecError(f"{spec_path}: map name '{name}' already defined by "
                                f"{entries[name].spec_path}")
            entries[name] = MapEntry(name, spec_path, float(scale))
    return entries


def generate(spec_path: str | os.PathLike, height_scale: float = 1.0) -> Heightmap:
    spec = load_spec(spec_path)
    res = float(spec["resolution_m"])
    sx, sy = spec["size_m"]
    shape = (int(round(sy / res)) + 1, int(round(sx / res)) + 1)
    rng = np.random.default_rng(spec["seed"])
    heights = FAMILIES[spec["family"]](rng, shape, res, spec.get("params", {})) * height_scale
    # Maps start at the world origin; each map keeps its own size and resolution.
    return Heightmap(heights.astype(np.float32), res, (0.0, 0.0),
                     meta={"spec": str(spec_path), "family": spec["family"],
                           "height_scale": height_scale})


def hillshade(hm: Heightmap, azimuth_deg: float = 315.0, altitude_deg: float = 45.0) -> np.ndarray:
    """uint8 shaded relief, north (+y) up, for previews."""
    gy, gx = np.gradient(hm.heights.astype(np.float64), hm.resolution)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    az, alt = np.radians(azimuth_deg), np.radians(altitude_deg)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return (np.clip(shade, 0, 1) * 255).astype(np.uint8)[::-1]


def build(spec_path: str, height_scale: float, out_npy: str, preview_png: str) -> Heightmap:
    """Generate one map, save heights + sidecar and a hillshade preview, atomically."""
    from .io import atomic_path

    hm = generate(spec_path, height_scale)
    hm.save(out_npy)
    with atomic_path(preview_png) as tmp:
        if not cv2.imwrite(str(tmp) + ".png", hillshade(hm)):
            raise OSError(f"could not write preview {preview_png}")
        os.replace(str(tmp) + ".png", tmp)
    return hm
