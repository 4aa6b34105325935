"""Big-DEM traversability map: `krocktrav travmap dem.tif` on a synthetic DEM of
200 x 200 m at 2 cm (10,001 x 10,001 samples), timed, with its peak memory.

    .venv/bin/python benchmarks/travmap_big.py [--size-m 200] [--threads 2] [--model M.pt]

The DEM (rolling hills, rocks and a few steps, UTM 32N, a no-data hole) is written as a
GeoTIFF block by block; then the CLI runs in a child process, exactly as a user runs it,
and this script prints its wall time and peak resident memory (getrusage of the child).
Without --model the shipped model is used (else an untrained `onepass` net of the same
patch geometry: the time does not depend on the weights). Targets: at most 10 min and
4 GB for 200 x 200 m on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RES = 0.02
ROWS_PER_BLOCK = 512


def heights(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Deterministic synthetic terrain at sample (rows, cols), float32 metres."""
    y = rows[:, None].astype(np.float64) * RES
    x = cols[None, :].astype(np.float64) * RES
    hills = 1.5 * np.sin(x / 17.0) * np.cos(y / 23.0) + 0.4 * np.sin((x + 2 * y) / 5.0)
    rocks = 0.06 * np.sin(x * 7.3) * np.sin(y * 6.1) + 0.03 * np.sin(x * 19.0 + y * 13.0)
    steps = 0.15 * np.floor(((x + y) % 40.0) / 10.0)
    return (hills + rocks + steps).astype(np.float32)


def write_dem(path: Path, size_m: float) -> tuple[int, int]:
    import rasterio
    from rasterio.transform import Affine
    from rasterio.windows import Window

    n = round(size_m / RES) + 1
    profile = {
        "driver": "GTiff",
        "width": n,
        "height": n,
        "count": 1,
        "dtype": "float32",
        "crs": "EPSG:32632",
        "transform": Affine(RES, 0.0, 500_000.0, 0.0, -RES, 5_200_000.0),
        "nodata": -9999.0,
        "tiled": True,
        "blockxsize": 512,
        "blockysize": 512,
        "compress": "deflate",
        "BIGTIFF": "IF_SAFER",
    }
    cols = np.arange(n)
    hole = (slice(n // 3, n // 3 + 100), slice(n // 2, n // 2 + 150))  # 2 x 3 m of no-data
    with rasterio.open(path, "w", **profile) as ds:
        for r0 in range(0, n, ROWS_PER_BLOCK):
            r1 = min(n, r0 + ROWS_PER_BLOCK)
            block = heights(np.arange(r0, r1), cols)
            rr = np.arange(r0, r1)
            inside = (rr >= hole[0].start) & (rr < hole[0].stop)
            block[np.ix_(inside, np.arange(hole[1].start, hole[1].stop))] = -9999.0
            ds.write(block, 1, window=Window(0, r0, n, r1 - r0))
    return n, n


def untrained_model(folder: Path) -> Path:
    import torch

    from krocktrav.learn import models, predictor

    geometry = {
        "pixels": 75,
        "resolution_m": 0.02,
        "behind_m": 0.52,
        "ahead_m": 0.96,
        "pose_row": 37,
        "pose_col": 26,
    }
    torch.manual_seed(0)
    net = models.build("onepass", geometry["pixels"]).eval()
    path = folder / "onepass.pt"
    torch.save(predictor.model_file("onepass", {}, geometry, 1.0, {}, net=net), path)
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-m", type=float, default=200.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--model", help="a model file (default: the shipped model)")
    ap.add_argument("--keep", help="folder to keep the DEM and the map in")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(a.keep or tmp)
        work.mkdir(parents=True, exist_ok=True)
        t = time.perf_counter()
        dem = work / f"dem_{a.size_m:g}m.tif"
        shape = write_dem(dem, a.size_m)
        print(
            f"DEM {shape[1]} x {shape[0]} samples ({a.size_m:g} x {a.size_m:g} m at {RES} m), "
            f"{dem.stat().st_size / 1e6:.0f} MB, written in {time.perf_counter() - t:.0f} s; "
            f"load average {os.getloadavg()[0]:.1f}",
            flush=True,
        )
        model = a.model
        if model is None:
            from krocktrav import models

            try:
                model = str(models.default_model())
            except Exception:  # no shipped model in this checkout yet
                model = str(untrained_model(work))
        out = work / "map"
        cmd = [sys.executable, "-m", "krocktrav", "travmap", str(dem), "--model", model]
        cmd += ["--threads", str(a.threads), "--out-dir", str(out)]
        t = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t
        if res.returncode != 0:
            sys.exit(f"travmap failed:\n{res.stderr[-3000:]}")
        peak_gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024**2
        info = json.loads((out / "travmap.json").read_text())
        tif = out / info["files"]["geotiff"]
        print(res.stderr.strip().splitlines()[-1])
        print(
            f"travmap {a.size_m:g} x {a.size_m:g} m: {wall:.0f} s wall ({info['seconds']:.0f} s "
            f"mapping, {info['method']}), peak RSS {peak_gb:.2f} GB; map "
            f"{info['shape']} -> {tif.stat().st_size / 1e6:.0f} MB GeoTIFF, unknown (min) "
            f"{info['unknown_fraction']['min']:.3f}; targets <= 600 s and <= 4 GB "
            f"(200 x 200 m, 2 cores); load average {os.getloadavg()[0]:.1f}"
        )


if __name__ == "__main__":
    main()
