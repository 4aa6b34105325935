"""Imported terrain: a user's heightmap or DEM file, resampled to the map's resolution.

Reads 8/16-bit PNG, .npy (with this package's .json sidecar), .npz and GeoTIFF (pixel
size from its tags), flips north-up files to our south-up rows and resamples onto the
map's grid; every error names the spec file and field. No-data cells (params.nodata,
NaN, a GeoTIFF's nodata tag) are filled by inpainting for the simulator and masked (the
mask follows the resampling); the terrain stage saves the mask beside the heights.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np

from krocktrav.errors import SpecError
from krocktrav.world.heightmap import MAX_GENERATED_SAMPLES

if TYPE_CHECKING:
    from krocktrav.world.context import SpecContext

IMPORT_SUFFIXES = (".png", ".npy", ".npz", ".tif", ".tiff")


def resolve_file(spec_path: Path, name: str) -> Path:
    """A spec's data file: relative to the spec, or `matplotlib:<name>` for its sample data."""
    if name.startswith("matplotlib:"):
        # Located without importing matplotlib, so catalog() stays fast.
        mpl = importlib.util.find_spec("matplotlib")
        root = Path(mpl.origin).parent if mpl and mpl.origin else Path("/nonexistent")
        return root / "mpl-data" / "sample_data" / name.split(":", 1)[1]
    p = Path(name)
    return p if p.is_absolute() else spec_path.parent / p


def _read_file(
    path: Path, p: dict[str, Any], spec_path: Path
) -> tuple[np.ndarray, list[float] | None, str, float, float | None]:
    """Raw values of the file, the resolution it states (if any), row 0's edge, the factor
    to metres (PNG: height_scale_m / full scale; 1 otherwise) and its own no-data value
    (a GeoTIFF's GDAL_NODATA tag)."""
    fld = "params.file"
    suffix = path.suffix.lower()
    if suffix == ".png":
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise SpecError.at(spec_path, fld, f"{path} is not a readable PNG")
        if img.ndim == 3:
            chans = img[..., :3]
            if not (chans == chans[..., :1]).all():
                raise SpecError.at(spec_path, fld, f"{path} is a colour PNG; heights must be grey")
            img = chans[..., 0]
        if img.dtype not in (np.uint8, np.uint16):
            raise SpecError.at(spec_path, fld, f"{path} is {img.dtype}; expected 8- or 16-bit")
        full = float(np.iinfo(img.dtype).max)
        return img, None, "north", p["height_scale_m"] / full, None
    if suffix == ".npy":
        arr = np.load(path, allow_pickle=False)
        stated = None
        side = path.with_suffix(".json")
        if side.is_file():  # a Heightmap saved by this package states its resolution
            import json

            info = json.loads(side.read_text())
            if "resolution_m" in info:
                stated = [float(info["resolution_m"])] * 2
        return arr, stated, "south", 1.0, None
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            key = p["key"] or (
                "elevation" if "elevation" in z.files else (z.files[0] if len(z.files) == 1 else "")
            )
            if key not in z.files:
                raise SpecError.at(
                    spec_path, "params.key", f"'{p['key']}' is not in {path}; it holds {z.files}"
                )
            return z[key], None, "north", 1.0, None
    # GeoTIFF (or a plain TIFF)
    import tifffile

    with tifffile.TiffFile(path) as tif:
        arr = tif.pages[0].asarray()
        stated = None
        geo = tif.geotiff_metadata or {}
        scale = geo.get("ModelPixelScale")
        model = int(geo.get("GTModelTypeGeoKey", 1))
        unit = {9001: 1.0, 9002: 0.3048, 9003: 1200 / 3937}.get(
            int(geo.get("ProjLinearUnitsGeoKey", 9001))
        )
        if scale is not None and model == 1 and unit is not None:  # projected, metric
            stated = [float(scale[0]) * unit, float(scale[1]) * unit]
        tag = tif.pages[0].tags.get(42113)  # GDAL_NODATA
        nodata = float(str(tag.value).strip("\x00")) if tag is not None else None
    return arr, stated, "north", 1.0, nodata


def import_heights(ctx: SpecContext) -> np.ndarray:
    """The heights of an `import` spec, resampled to its resolution_m (float32 metres)."""
    p, spec_path = ctx.params, ctx.spec_path
    spec = ctx.extra["spec"]
    path = resolve_file(spec_path, p["file"])
    if not path.is_file():
        raise SpecError.at(spec_path, "params.file", f"file {path} does not exist")
    try:
        raw, stated, row0, to_m, file_nodata = _read_file(path, p, spec_path)
    except SpecError:
        raise
    except Exception as e:  # a corrupt file: say which spec and field led to it
        raise SpecError.at(spec_path, "params.file", f"cannot read {path}: {e}") from e
    raw = np.asarray(raw)
    if raw.ndim != 2 or min(raw.shape) < 2 or not np.issubdtype(raw.dtype, np.number):
        raise SpecError.at(
            spec_path,
            "params.file",
            f"{path} holds a {raw.dtype} array of shape {raw.shape}; expected 2-D heights",
        )
    nodata = _nodata_mask(raw, [p["nodata"], file_nodata], path, spec_path)

    given = p["file_resolution_m"]
    if stated is not None and given is not None and not np.allclose(stated, given, rtol=1e-6):
        raise SpecError.at(
            spec_path,
            "params.file_resolution_m",
            f"{given} m/px does not match the file {path}, which states {stated} m/px",
        )
    native = given if given is not None else stated
    if native is None:
        raise SpecError.at(
            spec_path,
            "params.file_resolution_m",
            f"missing: {path.name} does not state its pixel size",
        )
    dx, dy = (v * p["horizontal_scale"] for v in native)

    if (p["row0"] if p["row0"] != "auto" else row0) == "north":
        raw, nodata = raw[::-1], nodata[::-1]  # our row 0 is the low-y (south) edge
    h = np.where(nodata, 0.0, raw.astype(np.float64)) * (to_m * p["vertical_scale"])
    if nodata.any():
        h = fill_nodata(h, nodata)

    res = spec["resolution_m"]
    ny_f, nx_f = h.shape
    # Node-aligned resampling: output sample i sits at file coordinate i*res/dx; the map keeps
    # the whole nodes that fit inside the file's extent.
    nx = int(np.floor((nx_f - 1) * dx / res + 1e-6)) + 1
    ny = int(np.floor((ny_f - 1) * dy / res + 1e-6)) + 1
    if min(nx, ny) < 2:
        raise SpecError.at(spec_path, "resolution_m", f"{res} m/px leaves fewer than 2 samples")
    if nx * ny > MAX_GENERATED_SAMPLES:
        raise SpecError.at(
            spec_path,
            "resolution_m",
            f"{nx}x{ny} samples is over the generator's limit {MAX_GENERATED_SAMPLES}",
        )
    if (nx, ny) != (nx_f, ny_f) or not (np.isclose(dx, res) and np.isclose(dy, res)):
        mx = (np.arange(nx, dtype=np.float32) * np.float32(res / dx))[None, :].repeat(ny, 0)
        my = (np.arange(ny, dtype=np.float32) * np.float32(res / dy))[:, None].repeat(nx, 1)
        # Cubic when upsampling keeps DEM slopes continuous; area-like when shrinking.
        interp = cv2.INTER_CUBIC if min(dx, dy) >= res else cv2.INTER_LINEAR
        src = h.astype(np.float32)
        # A map sample is no-data when its interpolation draws on a no-data cell: the mask
        # goes through the same blur and a linear remap, grown by one cell first for the
        # cubic's wider support.
        reach = nodata.astype(np.float32)
        if interp == cv2.INTER_CUBIC:
            reach = cv2.dilate(reach, np.ones((3, 3), np.uint8))
        if min(dx, dy) < res:  # pre-blur to avoid aliasing when shrinking
            k = max(1, int(round(res / min(dx, dy))))
            src = cv2.blur(src, (k, k), borderType=cv2.BORDER_REPLICATE)
            reach = cv2.blur(reach, (k, k), borderType=cv2.BORDER_REPLICATE)
        h = cv2.remap(src, mx, my, interp, borderMode=cv2.BORDER_REPLICATE)
        remapped = cv2.remap(reach, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        nodata = remapped > 0
    if nodata.all():
        raise SpecError.at(
            spec_path, "params.nodata", f"every sample of the map from {path} is no-data"
        )
    if p["subtract_min"]:  # after resampling, so cubic overshoot cannot dip below 0
        h = h - h[~nodata].min()
    h = h + p["offset_m"]
    size = [(nx - 1) * res, (ny - 1) * res]
    if spec["size_m"] is not None and not np.allclose(spec["size_m"], size, atol=res / 2):
        raise SpecError.at(
            spec_path,
            "size_m",
            f"{spec['size_m']} m does not match the file: {nx_f}x{ny_f} px at "
            f"{[dx, dy]} m/px (params.file_resolution_m x horizontal_scale) "
            f"give {size[0]:g} x {size[1]:g} m",
        )
    ctx.meta = {
        "source_file": str(path),
        "source_shape": [ny_f, nx_f],
        "source_resolution_m": list(native),
        "horizontal_scale": p["horizontal_scale"],
        "vertical_scale": p["vertical_scale"],
        "nodata_value": p["nodata"] if p["nodata"] is not None else file_nodata,
    }
    ctx.nodata = nodata
    return h.astype(np.float32)


# Inpainting radius (cells): the neighbourhood each filled cell draws on.
_FILL_RADIUS = 5


def _nodata_mask(raw: np.ndarray, values: list, path: Path, spec_path: Path) -> np.ndarray:
    """Cells that hold a no-data value (params.nodata, the file's tag) or NaN; infinite
    heights are an error (a corrupt file, not a marker)."""
    mask = np.zeros(raw.shape, bool)
    if np.issubdtype(raw.dtype, np.floating):
        inf = int(np.isinf(raw).sum())
        if inf:
            raise SpecError.at(spec_path, "params.file", f"{path} has {inf} infinite heights")
        mask |= np.isnan(raw)
    for v in values:
        if v is not None:
            mask |= raw == v
    if mask.all():
        raise SpecError.at(
            spec_path, "params.nodata", f"every cell of {path} is no-data ({values}, NaN)"
        )
    return mask


def fill_nodata(h: np.ndarray, nodata: np.ndarray) -> np.ndarray:
    """Heights for the simulator where the file has none: Navier-Stokes inpainting from the
    valid cells around (OpenCV cv2.inpaint, INPAINT_NS, radius _FILL_RADIUS cells), so a
    hole is bridged by a smooth surface rather than a cliff; deterministic. (OpenCV 5.1's
    INPAINT_TELEA returns garbage on float32 images.) Everything else masks these cells."""
    base = float(h[~nodata].mean())  # inpainted in float32 around a small offset
    src = np.where(nodata, 0.0, h - base).astype(np.float32)
    filled = cv2.inpaint(src, nodata.astype(np.uint8), _FILL_RADIUS, cv2.INPAINT_NS)
    return np.where(nodata, filled.astype(np.float64) + base, h)


# --------------------------------------------------------------------------- previews
