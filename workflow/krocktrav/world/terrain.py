"""The terrain stage: generate a map from its spec, save heights, sidecar and preview.

Heights are float32 metres, deterministic per seed; the map's origin is (0, 0). An
imported DEM's no-data cells are filled and masked (<map>.nodata.npy, docs/formats.md).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from krocktrav.errors import SpecError
from krocktrav.world.context import SpecContext
from krocktrav.world.families import FAMILIES
from krocktrav.world.heightmap import Heightmap
from krocktrav.world.preview import preview_image, write_png
from krocktrav.world.spec import load_spec


def _shape_of(spec: dict[str, Any]) -> tuple[int, int]:
    res = spec["resolution_m"]
    sx, sy = spec["size_m"]
    return (round(sy / res) + 1, round(sx / res) + 1)


def _heights(spec: dict[str, Any], spec_path: Path) -> tuple[np.ndarray, SpecContext]:
    """The family's heights, and its context with what it returned beside them."""
    fam = FAMILIES[spec["family"]]
    extra: dict[str, Any] = {"spec": spec}
    if spec["family"] == "rocks" and spec["params"]["base"] is not None:
        b = spec["params"]["base"]
        extra["base"] = _heights(b, b["_path"])[0]
    shape = _shape_of(spec) if spec["size_m"] is not None else (0, 0)
    axes = {k: (p.axis or "x") for k, p in fam.params.items()}
    ctx = SpecContext(
        shape, spec["resolution_m"], spec["params"], spec["seed"], spec_path, axes, extra
    )
    return fam.func(ctx), ctx


def generate(spec_path: str | os.PathLike, height_scale: float = 1.0) -> Heightmap:
    """The map a spec defines, at one of its height scales; float32 metres, origin (0, 0)."""
    spec_path = Path(spec_path)
    spec = load_spec(spec_path)
    heights, ctx = _heights(spec, spec_path)
    heights = np.asarray(heights, np.float32) * np.float32(height_scale)
    if not np.isfinite(heights).all():
        bad = int((~np.isfinite(heights)).sum())
        fld = "params.file" if spec["family"] == "import" else "params"
        raise SpecError.at(spec_path, fld, f"gives {bad} NaN or infinite heights")
    meta = {
        "spec": str(spec_path),
        "family": spec["family"],
        "seed": spec["seed"],
        "height_scale": float(height_scale),
        "params": {k: v for k, v in spec["params"].items() if k != "base"},
    }
    if spec["family"] == "probe" and spec["height_scales"] != [1.0]:
        raise SpecError.at(
            spec_path, "height_scales", "a probe map's cells have known sizes: give none"
        )
    # An import's source; a probe map's cells (start poses, for the 'cells' spawn).
    meta.update(ctx.meta)
    if spec["description"]:
        meta["description"] = spec["description"]
    return Heightmap(heights, spec["resolution_m"], (0.0, 0.0), meta, ctx.nodata)


# --------------------------------------------------------------------------- imports


def build(spec_path: str, height_scale: float, out_npy: str, preview_png: str) -> Heightmap:
    """Generate one map, save heights + sidecar and a hillshade preview, atomically."""
    hm = generate(spec_path, height_scale)
    hm.save(out_npy)
    write_png(preview_png, preview_image(hm))
    return hm
