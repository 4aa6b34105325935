"""Time to generate every map of the library: heights, .json sidecar and hillshade preview.

    .venv/bin/python benchmarks/terrain_speed.py [--maps maps] [--jobs 2] [--sheet]

Each map is built as the workflow builds it (terrain.build: generate, save .npy + .json,
write the preview PNG) into a temporary folder; the figure printed is wall time for all.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

from krocktrav.world import preview, spec, terrain


def _one(args: tuple[str, str, float, str]) -> tuple[str, float, tuple[int, int]]:
    name, spec, scale, out = args
    t = time.perf_counter()
    hm = terrain.build(spec, scale, f"{out}/{name}.npy", f"{out}/{name}.png")
    return name, time.perf_counter() - t, hm.heights.shape


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="maps")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sheet", action="store_true", help="also time the contact sheet")
    a = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        cat = spec.catalog(a.maps)
        t_cat = time.perf_counter() - t0
        jobs = [(n, str(e.spec_path), e.height_scale, out) for n, e in cat.items()]
        with ProcessPoolExecutor(a.jobs) as pool:
            results = list(pool.map(_one, jobs))
        total = time.perf_counter() - t0
        samples = sum(s[0] * s[1] for _, _, s in results)
        slow = sorted(results, key=lambda r: -r[1])[:3]
        print(f"catalog: {len(cat)} maps in {t_cat * 1000:.0f} ms")
        print(
            f"generated {len(results)} maps ({samples / 1e6:.1f} M samples) with "
            f"{a.jobs} processes in {total:.2f} s"
        )
        print("slowest: " + ", ".join(f"{n} {dt:.2f} s" for n, dt, _ in slow))
        if a.sheet:
            t = time.perf_counter()
            preview.contact_sheet([f"{out}/{n}.npy" for n, *_ in results], f"{out}/sheet.png")
            print(f"contact sheet: {time.perf_counter() - t:.2f} s")


if __name__ == "__main__":
    main()
