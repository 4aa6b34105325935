"""Oriented traversability maps: the model's calibrated probability over (x, y, heading).

`run` writes the map of one heightmap or GeoTIFF DEM by one model file into a folder: the
arrays (or, for a GeoTIFF DEM, one GeoTIFF), travmap.json and the pictures (docs/travmap.md,
docs/formats.md). The values are computed in use.travmap_compute (the grid, the one-pass
and patch paths: `compute`, `TravMap`), big maps tile by tile in use.travmap_tiles (`tiles`,
`compute_tiled`); their public names are re-exported here.
"""

from __future__ import annotations

import hashlib
import logging
import time
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import read_json, write_json
from krocktrav.use import oriented_maps
from krocktrav.use.travmap_compute import (
    TravMap,
    check_fits,
    classify_poses,
    compute,
    geometry_of,
    grid_xy,
    headings,
    known,
    lattice_poses,
)
from krocktrav.use.travmap_tiles import TILE_PX, compute_tiled, reach_m, tiles
from krocktrav.world.heightmap import Heightmap

__all__ = [
    "FILES",
    "GEOTIFF_FILES",
    "SPREAD_FILES",
    "TILE_PX",
    "TravMap",
    "check_fits",
    "classify_poses",
    "compute",
    "compute_tiled",
    "default_out_dir",
    "geometry_of",
    "grid_xy",
    "headings",
    "known",
    "lattice_poses",
    "reach_m",
    "run",
    "sha256",
    "tiles",
]

log = logging.getLogger(__name__)


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


FILES = {
    **oriented_maps.FILES,  # headings.npy, min.npy, mean.npy
    "min_png": "min.png",
    "headings_png": "headings.png",
    "view3d_png": "view3d.png",
}
# With an ensemble's members: its spread and its picture.
SPREAD_FILES = {"spread": oriented_maps.SPREAD, "spread_png": "spread.png"}
# A GeoTIFF DEM's map: one GeoTIFF instead of the arrays.
GEOTIFF_FILES = {"geotiff": "travmap.tif"} | {k: v for k, v in FILES.items() if k.endswith("_png")}
# Pictures of a big map are drawn from a decimated copy of at most this many grid points
# a side (a 10,000-sample hillshade would take GBs and show nothing more).
_PREVIEW_SIDE = 800


def _every(hm: Heightmap, f: int) -> Heightmap:
    """Every f-th map sample (and its no-data), for the pictures of a big map."""
    return Heightmap(
        hm.heights[::f, ::f],
        hm.resolution * f,
        hm.origin,
        nodata=None if hm.nodata is None else hm.nodata[::f, ::f],
    )


def _preview(hm: Heightmap, tm: TravMap) -> tuple[Heightmap, TravMap]:
    """Decimated map and values for the pictures: the kept map samples are the kept grid
    points', so the pictures line up."""
    ny, nx = tm.probability.shape[1:]
    q = max(1, -(-max(ny, nx) // _PREVIEW_SIDE))
    if q == 1:
        return hm, tm
    small = _every(hm, q * tm.stride_px)
    sub = TravMap(
        np.ascontiguousarray(tm.probability[:, ::q, ::q]),
        tm.headings_rad,
        1,
        tm.resolution_m * q,
        tm.origin_m,
        tm.method,
        tm.pose_offset_max_m,
        tm.seconds,
    )
    return small, sub


def _spread(hm, pred, tm: TravMap, member_paths, model_path, how) -> np.ndarray | None:
    """The standard deviation over the model and its ensemble members of the calibrated
    probability at every grid point and heading (NaN where unknown); None without members.
    A member must be the same network on the same patch geometry."""
    if not member_paths:
        return None
    from krocktrav.learn import predictor

    stride_px, method, tile_px = how
    probs = [tm.probability]
    for f in member_paths:
        member = predictor.load(f)
        if member.name != pred.name or member.geometry != pred.geometry:
            raise DataError(
                f"{f}: ensemble member {member.name} does not match {model_path} "
                f"({pred.name}; a member is the same network on the same patch geometry)"
            )
        n = len(tm.headings_rad)
        probs.append(compute_tiled(hm, member, n, stride_px, method, tile_px).probability)
    return np.std(np.stack(probs), axis=0).astype(np.float32)


def default_out_dir(heightmap_path: str) -> str:
    """<heightmap name>_travmap, in the current folder."""
    return f"{Path(heightmap_path).stem}_travmap"


def run(
    heightmap_path: str,
    model_path: str | None,
    out_dir: str | None,
    n_headings: int | None = None,
    stride_px: int | None = None,
    geometry_json: str | None = None,
    run_info_json: str | None = None,
    method: str = "auto",
    threads: int = 2,
    tile_px: int = TILE_PX,
    member_paths: list[str] | None = None,
) -> dict:
    """Write the oriented map of one heightmap by one model file into `out_dir`
    (docs/formats.md): the arrays (or, for a GeoTIFF DEM, one GeoTIFF), travmap.json and
    the pictures.

    `model_path` None: the model shipped with the package (krocktrav.models). `out_dir`
    None: <heightmap name>_travmap in the current folder. `geometry_json` (a
    patches/<map>/geometry.json or dataset/geometry.json) is the patch geometry the study
    cut for this map; a model of another geometry (patch resolution or calibration) is
    refused. `run_info_json` (selected.json or a point's metrics.json) gives the model's
    MLflow run id for the record. `n_headings` and `stride_px` None: the config's
    defaults (travmap.headings, travmap.stride_px). `member_paths`: model files of the
    same network on other seeds (the study's ensemble): the folder then holds the spread
    of the model's and their probabilities (spread.npy, spread.png); the probabilities
    stay the model's own."""
    import torch

    from krocktrav import config
    from krocktrav import models as shipped
    from krocktrav.learn import predictor
    from krocktrav.use import geotiff, travmap_figures

    torch.set_num_threads(threads)
    n_headings = config.default("travmap", "headings") if n_headings is None else n_headings
    stride_px = config.default("travmap", "stride_px") if stride_px is None else stride_px
    if model_path is None:
        model_path = str(shipped.default_model())
    out_dir = out_dir or default_out_dir(heightmap_path)
    pred = predictor.load(model_path)
    geo = geometry_of(pred, model_path)
    if geometry_json is not None:
        try:
            pred.check_geometry(read_json(geometry_json), geometry_json)
        except DataError as e:
            raise DataError(f"{model_path}: {e}") from e
    as_geotiff = geotiff.is_geotiff(heightmap_path)
    if as_geotiff:
        hm, ref = geotiff.read_dem(heightmap_path, geo.resolution_m)
    else:
        hm, ref = Heightmap.load(heightmap_path, nodata=True), None
    check_fits(hm, geo, heightmap_path)
    out = Path(out_dir)
    gx, gy = grid_xy(hm, stride_px)
    files = GEOTIFF_FILES if as_geotiff else FILES
    spread = None
    if member_paths and as_geotiff:
        raise DataError(
            f"{heightmap_path}: an ensemble's spread (--members) is written for heightmap "
            "arrays only, not yet into a GeoTIFF; run without --members"
        )
    if spread_files := (member_paths and SPREAD_FILES):
        files = {**files, **spread_files}
    if as_geotiff:
        # Streamed: each tile goes to the GeoTIFF; only the minimum (for its unknown
        # fraction) and a decimated copy (for the pictures) stay whole.
        minimum = np.full((len(gy), len(gx)), np.nan, np.float32)
        q = max(1, -(-max(len(gx), len(gy)) // _PREVIEW_SIDE))
        kept = np.full((n_headings, -(-len(gy) // q), -(-len(gx) // q)), np.nan, np.float32)
        t0, unknown_count = time.perf_counter(), 0
        with geotiff.MapWriter(
            out / files["geotiff"], ref, stride_px, headings(n_headings), (len(gy), len(gx))
        ) as w:
            for gi, gj, block, tile in tiles(hm, pred, n_headings, stride_px, method, tile_px):
                w.write(gi, gj, block)
                last = tile
                unknown_count += int(np.isnan(block).sum())
                h_, w_ = block.shape[1:]
                minimum[gi : gi + h_, gj : gj + w_] = block.min(axis=0)
                # Tiles start on multiples of q only by chance: pick the kept points.
                rows = np.arange(-(-gi // q) * q, gi + h_, q)
                cols = np.arange(-(-gj // q) * q, gj + w_, q)
                kept[:, (rows // q)[:, None], (cols // q)[None, :]] = block[
                    :, (rows - gi)[:, None], (cols - gj)[None, :]
                ]
        # The pictures: every q-th grid point, on the map samples under them.
        f = q * stride_px
        pic_hm = _every(hm, f)
        tm = pic_tm = TravMap(
            kept,
            last.headings_rad,
            1,
            f * hm.resolution,
            hm.origin,
            last.method,
            last.pose_offset_max_m,
            time.perf_counter() - t0,
        )
        unknown = {
            "headings": unknown_count / (n_headings * minimum.size),
            "min": float(np.isnan(minimum).mean()),
        }
        shape = [n_headings, len(gy), len(gx)]
    else:
        tm = compute_tiled(hm, pred, n_headings, stride_px, method, tile_px)
        spread = _spread(hm, pred, tm, member_paths, model_path, (stride_px, method, tile_px))
        pic_hm, pic_tm = _preview(hm, tm)
        unknown = {
            "headings": float(np.isnan(tm.probability).mean()),
            "min": float(np.isnan(tm.minimum).mean()),
        }
        shape = list(tm.probability.shape)
    run_info = read_json(run_info_json) if run_info_json else {}
    name = Path(heightmap_path).stem
    nodata = hm.nodata
    info = {
        "map": name,
        "value": "calibrated probability that the robot advances more than the model's "
        "threshold over its window from this pose; NaN = unknown (patch off the map or "
        "touching no-data)",
        "shape": shape,
        "headings_rad": headings(n_headings).tolist(),
        "headings_deg": np.degrees(headings(n_headings)).tolist(),
        "stride_px": stride_px,
        "resolution_m": stride_px * hm.resolution,
        "origin_m": list(hm.origin),
        "heightmap": {
            "shape": list(hm.shape),
            "resolution_m": hm.resolution,
            "origin_m": list(hm.origin),
            "nodata_cells": int(nodata.sum()) if nodata is not None else 0,
        },
        "method": tm.method,
        "pose_offset_max_m": tm.pose_offset_max_m,
        "unknown_fraction": unknown,
        "model": {
            "file": str(model_path),
            "sha256": sha256(model_path),
            "name": pred.name,
            "temperature": pred.temperature,
            "bias": pred.bias,
            "run_id": run_info.get("run_id"),
            "geometry": pred.geometry,
        },
        "seconds": tm.seconds,
        "files": files,
    }
    if as_geotiff:
        info["geotiff"] = {
            "crs": ref.crs.to_string(),
            "transform": list(ref.grid_transform(stride_px, len(gy)))[:6],
            "bands": geotiff.band_names(np.degrees(headings(n_headings))),
            "nodata": "NaN",
            "source": ref.source,
        }
    if spread is not None:
        info["spread"] = {
            "members": 1 + len(member_paths),
            "models": [str(model_path), *map(str, member_paths)],
            "value": "standard deviation over the ensemble's members of the calibrated "
            "probability (headings.npy holds the first member's own)",
        }
    travmap_figures.draw_all(pic_hm, pic_tm, name, out, files)
    if spread is not None:
        q = max(1, -(-max(spread.shape[1:]) // _PREVIEW_SIDE))
        travmap_figures.draw_spread(
            pic_hm,
            pic_tm,
            np.fmax.reduce(spread[:, ::q, ::q], axis=0),
            name,
            out / files["spread_png"],
        )
    if as_geotiff:
        write_json(out / oriented_maps.SIDECAR, info)
    else:  # the arrays and the sidecar through the one writer of the oriented-map files
        ny, nx = tm.probability.shape[1:]
        d = tm.resolution_m
        maps = oriented_maps.OrientedMaps(
            tm.probability,
            tm.headings_rad,
            tm.origin_m[0] + d * np.arange(nx),
            tm.origin_m[1] + d * np.arange(ny),
            spread=spread,
        )
        oriented_maps.save(maps, out, **info)
    log.info("travmap %s: %s, unknown %s -> %s", name, tm.method, unknown, out)
    return info
