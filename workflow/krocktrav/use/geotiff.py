"""GeoTIFF in and out for traversability maps, through rasterio (GDAL).

A DEM is read with its CRS and affine transform; no-data (the file's nodata value, its
mask, NaN) is marked; a DEM whose pixel size is not the model's patch resolution is
resampled to it by GDAL's warper (bilinear when upsampling, area average when shrinking).
Rows are flipped to this package's south-up order (row 0 is the low-y edge), so x is
easting and y northing and heading 0 points east, counter-clockwise.

The map goes out as a float32 GeoTIFF in the DEM's CRS: one band per heading, then the
minimum and the mean over headings, NaN as nodata. Each output pixel is centred on its
grid pose, so with stride 1 on a DEM at the model's resolution the output transform is
the DEM's; with stride s a pixel is s DEM pixels wide.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import atomic_path
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)

SUFFIXES = (".tif", ".tiff")
# Relative pixel-size difference below which a DEM is taken at the model's resolution.
_SAME_RES_RTOL = 1e-6


def is_geotiff(path: str | Path) -> bool:
    return Path(path).suffix.lower() in SUFFIXES


@dataclass
class GeoRef:
    """Where the (resampled) DEM's samples lie: CRS, north-up affine transform of the
    heightmap's pixels, its row count, and whether rows were flipped to south-up."""

    crs: object  # rasterio.crs.CRS
    transform: object  # affine.Affine (rasterio.transform.Affine)
    rows: int
    flipped: bool
    source: dict

    def grid_transform(self, stride_px: int, grid_rows: int):
        """Transform of a map sampled at every stride_px-th heightmap sample (rows in the
        file's order): output pixel (r, c) is centred on its grid pose."""
        from rasterio.transform import Affine

        s = stride_px
        # DEM pixel coordinate of output pixel centre (c + 0.5, r + 0.5) is
        # (c s + 0.5, r0 + r s + 0.5): r0 is the file row of the first output row.
        r0 = self.rows - 1 - (grid_rows - 1) * s if self.flipped else 0
        shift = Affine.translation(0.5 - 0.5 * s, r0 + 0.5 - 0.5 * s)
        return self.transform @ shift @ Affine.scale(s)


def _metres_per_unit(crs, path: Path) -> float:
    if crs is None:
        raise DataError(f"{path}: the GeoTIFF has no CRS; assign a projected CRS in metres")
    if not crs.is_projected:
        raise DataError(
            f"{path}: CRS {crs.to_string()} is not projected (degrees); reproject the DEM "
            "to a projected CRS in metres (e.g. its UTM zone: gdalwarp -t_srs EPSG:326xx)"
        )
    return float(crs.linear_units_factor[1])


def read_dem(path: str | Path, resolution_m: float) -> tuple[Heightmap, GeoRef]:
    """The DEM at `path` as a Heightmap at `resolution_m` (the model's patch resolution,
    origin (0, 0) at the south-west sample), and where it lies (GeoRef)."""
    import rasterio
    from rasterio.enums import Resampling
    from rasterio.transform import Affine
    from rasterio.warp import reproject

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: DEM file does not exist")
    try:
        ds = rasterio.open(path)
    except rasterio.errors.RasterioIOError as e:
        raise DataError(f"{path}: not a readable GeoTIFF ({e})") from e
    with ds:
        t, crs = ds.transform, ds.crs
        if t.b != 0 or t.d != 0:
            raise DataError(f"{path}: rotated or sheared transform {tuple(t)[:6]}; not supported")
        unit = _metres_per_unit(crs, path)
        # float32 whatever the file's type (an int16 DEM cannot hold NaN), its scale
        # and offset applied (GDAL's per-band metadata).
        masked = ds.read(1, masked=True, out_dtype="float32")
        scale, offset = ds.scales[0], ds.offsets[0]
        if (scale, offset) != (1.0, 0.0):
            masked = masked * np.float32(scale) + np.float32(offset)
        nodata_value = ds.nodata
        source = {
            "file": str(path),
            "shape": [ds.height, ds.width],
            "pixel_size": [abs(t.a), abs(t.e)],
            "crs": crs.to_string(),
            "nodata_value": None if nodata_value is None else float(nodata_value),
        }
    raw = np.asarray(masked.filled(np.nan), np.float32)
    nodata = np.ma.getmaskarray(masked) | ~np.isfinite(raw)
    del masked
    if nodata.all():
        raise DataError(f"{path}: every cell is no-data ({nodata_value}, NaN)")
    dx, dy = abs(t.a) * unit, abs(t.e) * unit
    if not (math.isclose(dx, resolution_m, rel_tol=_SAME_RES_RTOL) and math.isclose(dy, dx)):
        # GDAL's warper does the resampling (and its no-data handling) better than cv2.
        w = max(1, math.floor(raw.shape[1] * dx / resolution_m + 1e-6))
        h = max(1, math.floor(raw.shape[0] * dy / resolution_m + 1e-6))
        step = resolution_m / unit
        dst_t = Affine(math.copysign(step, t.a), 0, t.c, 0, math.copysign(step, t.e), t.f)
        shrinking = min(dx, dy) < resolution_m
        how = Resampling.average if shrinking else Resampling.bilinear
        heights = np.full((h, w), np.nan, np.float32)
        reproject(
            np.where(nodata, np.nan, raw),
            heights,
            src_transform=t,
            src_crs=crs,
            dst_transform=dst_t,
            dst_crs=crs,
            resampling=how,
            src_nodata=np.nan,
            dst_nodata=np.nan,
        )
        # A sample is no-data where its interpolation drew on a no-data cell at all.
        reach = np.zeros((h, w), np.float32)
        reproject(
            nodata.astype(np.float32),
            reach,
            src_transform=t,
            src_crs=crs,
            dst_transform=dst_t,
            dst_crs=crs,
            resampling=how,
        )
        nodata = (reach > 0) | ~np.isfinite(heights)
        raw, t = heights, dst_t
        log.info("%s: resampled %g x %g m/px -> %g m/px (%s)", path, dx, dy, resolution_m, how)
    if min(raw.shape) < 2:
        raise DataError(f"{path}: {raw.shape} samples at {resolution_m} m; need at least 2 x 2")
    if nodata.all():
        raise DataError(f"{path}: every sample is no-data after resampling to {resolution_m} m")
    flipped = t.e < 0  # north-up file: its first row is our last
    if flipped:
        raw, nodata = raw[::-1], nodata[::-1]
    if nodata.any():
        # Never read where it matters (a patch touching no-data is unknown); finite for
        # the Heightmap and the network's canvas.
        fill = np.float32(np.mean(raw, where=~nodata, dtype=np.float64))  # no copy of raw
        raw = np.where(nodata, fill, raw)
    hm = Heightmap(
        np.ascontiguousarray(raw, np.float32),
        resolution_m,
        (0.0, 0.0),
        {"source": source},
        np.ascontiguousarray(nodata),
    )
    return hm, GeoRef(crs, t, raw.shape[0], flipped, source)


def band_names(headings_deg: np.ndarray) -> list[str]:
    return [f"heading {d:g} deg (0 = east, counter-clockwise)" for d in headings_deg] + [
        "minimum over headings",
        "mean over headings",
    ]


class MapWriter:
    """The oriented map as a GeoTIFF, written tile by tile (bounded memory) to a temporary
    file beside `path`, moved into place on success (io.atomic_path)."""

    def __init__(self, path: str | Path, ref: GeoRef, stride_px: int, headings_rad, grid_shape):
        self.path, self.ref = Path(path), ref
        self.k = len(headings_rad)
        self.rows, self.cols = grid_shape
        self.transform = ref.grid_transform(stride_px, self.rows)
        self.headings_deg = np.degrees(np.asarray(headings_rad))

    def __enter__(self) -> MapWriter:
        import rasterio

        self._atomic = atomic_path(self.path)
        tmp = self._atomic.__enter__()
        tiled = self.rows >= 256 and self.cols >= 256
        self._ds = rasterio.open(
            tmp,
            "w",
            driver="GTiff",
            width=self.cols,
            height=self.rows,
            count=self.k + 2,
            dtype="float32",
            crs=self.ref.crs,
            transform=self.transform,
            nodata=float("nan"),
            compress="deflate",
            predictor=3,  # floating-point predictor: smaller files of smooth maps
            tiled=tiled,
            **({"blockxsize": 256, "blockysize": 256} if tiled else {}),
            BIGTIFF="IF_SAFER",
        )
        for i, name in enumerate(band_names(self.headings_deg), start=1):
            self._ds.set_band_description(i, name)
        self._ds.update_tags(
            value="calibrated probability that Krock advances from the pose; NaN = unknown",
            headings_deg=",".join(f"{d:g}" for d in self.headings_deg),
        )
        return self

    def write(self, row0: int, col0: int, block: np.ndarray) -> None:
        """Grid rows row0.. and columns col0.. (south-up, grid order) of (K, h, w) values;
        the minimum and mean bands are computed here."""
        from rasterio.windows import Window

        k, h, w = block.shape
        bands = np.concatenate([block, block.min(axis=0)[None], block.mean(axis=0)[None]])
        r = self.rows - row0 - h if self.ref.flipped else row0
        if self.ref.flipped:
            bands = bands[:, ::-1]
        self._ds.write(np.ascontiguousarray(bands, np.float32), window=Window(col0, r, w, h))

    def __exit__(self, *exc) -> None:
        self._ds.close()
        self._atomic.__exit__(*exc)
