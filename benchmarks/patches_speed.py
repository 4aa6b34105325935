"""Patch cutting speed on one core: patches.cut (one cv2.warpAffine per patch) vs the
straightforward per-patch numpy loop (patches.cut_loop), timed in the same run.

    .venv/bin/python benchmarks/patches_speed.py [--n 20000] [--loop-n 1000]

Geometry: Krock's measured footprint (sim.body.gait_footprint) and
results/small/calibration.json when it exists (else the reference speed, 0.35 m/s over
2 s), plus the prior thesis's 0.72 m
behind / 0.84 m ahead for comparison. Map: 10 x 10 m at 2 cm, smooth random terrain;
poses at least 0.44 m from the edge (the cleaning margin), uniform yaw. Prints
patches/s for both, their ratio and the largest difference between the two (m).
"""

from __future__ import annotations

import os

# One core: set before numpy / OpenCV start their thread pools.
for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

from krocktrav.data.patches import cut, cut_loop, geometry  # noqa: E402
from krocktrav.world.heightmap import Heightmap  # noqa: E402

TARGET = 20_000  # patches/s on one core (issue 6)
CALIBRATION = Path("results/small/calibration.json")


def terrain(seed: int = 0) -> Heightmap:
    rng = np.random.default_rng(seed)
    h = cv2.GaussianBlur(rng.normal(0, 1, (501, 501)).astype(np.float32), (0, 0), 6)
    return Heightmap(h / h.std() * 0.1, 0.02, (0.0, 0.0))


def poses(hm: Heightmap, n: int, seed: int = 1) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    xmin, xmax, ymin, ymax = hm.bounds
    m = 0.44
    return (
        rng.uniform(xmin + m, xmax - m, n),
        rng.uniform(ymin + m, ymax - m, n),
        rng.uniform(-np.pi, np.pi, n),
    )


def best_rate(f, n: int, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return n / best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20_000, help="patches per vectorised timing")
    ap.add_argument("--loop-n", type=int, default=1_000, help="patches for the loop timing")
    ap.add_argument("--repeats", type=int, default=5, help="best of this many timings")
    a = ap.parse_args()
    cv2.setNumThreads(1)

    from krocktrav.sim.body import gait_footprint

    robot = gait_footprint()
    if CALIBRATION.exists():
        cal = json.loads(CALIBRATION.read_text())
        source = str(CALIBRATION)
    else:
        cal = {"max_advancement_m": 0.35 * 2.0}
        source = "reference speed 0.35 m/s x 2 s"
    cases = {
        f"Krock footprint + {source}": geometry(robot, cal, 0.02),
        "prior thesis (0.72 m behind, 0.84 m ahead)": geometry(
            {"behind_m": 0.72, "ahead_m": 0.14}, {"max_advancement_m": 0.70}, 0.02
        ),
    }
    hm = terrain()
    x, y, yaw = poses(hm, a.n)
    print(
        f"one core (cv2 threads {cv2.getNumThreads()}), map {hm.shape[1]}x{hm.shape[0]} px "
        f"at {hm.resolution} m, {a.n} poses (loop: first {a.loop_n}), best of {a.repeats}"
    )
    ok, k = True, a.loop_n
    for name, geo in cases.items():
        fast, outside = cut(hm, x, y, yaw, geo)
        slow = cut_loop(hm, x[:k], y[:k], yaw[:k], geo)
        err = float(np.abs(fast[:k] - slow).max())
        vec = best_rate(lambda g=geo: cut(hm, x, y, yaw, g), a.n, a.repeats)
        loop = best_rate(
            lambda g=geo: cut_loop(hm, x[:k], y[:k], yaw[:k], g), k, max(1, a.repeats // 2)
        )
        met = vec >= TARGET and err < 1e-4
        ok &= met or geo is not cases[next(iter(cases))]  # the target is on our geometry
        print(
            f"{name}: {geo.pixels}x{geo.pixels} px, "
            f"{(outside > 0).mean():.1%} of patches reach off the map"
        )
        print(
            f"  vectorised {vec:,.0f} patches/s | loop {loop:,.0f} patches/s | "
            f"ratio {vec / loop:.1f}x | max |cut - cut_loop| {err:.2e} m | "
            f"{'>=' if met else 'BELOW'} {TARGET:,}/s"
        )
    print(
        f"target {TARGET:,} patches/s and < 1e-4 m on the project geometry: "
        f"{'met' if ok else 'NOT met'} (timings vary with other load on the machine)"
    )


if __name__ == "__main__":
    main()
