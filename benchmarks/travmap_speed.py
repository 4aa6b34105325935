"""Traversability-map speed: one pass over each rotated map against cutting and classifying
patches, in the same run, on a map of at least 32 x 32 m at 2 cm (1601 x 1601 samples),
32 headings, 5 px stride (10 cm: the wheeled-robot paper's 3,200 patches per square metre).

    .venv/bin/python benchmarks/travmap_speed.py [--size-m 32] [--threads 2] [--model M.pt]
        [--readme README.md]

Prints the one-pass time, ms per square metre beside the paper's ~350 ms, and the patch
path's time for the same map (measured on a random sample of the poses, then scaled to
all of them: classifying every pose that way takes tens of minutes). Without --model an
untrained `onepass` network of the study's patch geometry is used: the speed does not
depend on the weights. Target: at most 20 s for 32 x 32 m on 2 cores. With --readme, the
printed lines go between `<!-- table:travmap_speed -->` and its end marker of that file.
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from krocktrav.learn import models, predictor
from krocktrav.use import travmap
from krocktrav.world.terrain import generate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_tables import put_file  # noqa: E402

PAPER_MS_PER_M2 = 350.0  # Chavez-Garcia et al. 2018: ~3,200 patches per m^2 in ~350 ms
# The full study's patch geometry (Krock's footprint on the training maps' terrain and the
# calibrated reach at 2 cm: results/dataset/geometry.json of the default config at 84a81f3).
GEOMETRY = {
    "pixels": 85,
    "resolution_m": 0.02,
    "behind_m": 0.66,
    "ahead_m": 1.02,
    "pose_row": 42,
    "pose_col": 33,
}


def model_file(name: str, folder: Path) -> Path:
    torch.manual_seed(0)
    net = models.build(name, GEOMETRY["pixels"]).eval()
    path = folder / f"{name}.pt"
    torch.save(predictor.model_file(name, {}, GEOMETRY, 1.0, {}, net=net), path)
    return path


def terrain(size_m: float, folder: Path):
    spec = {
        "family": "rocks",
        "seed": 3,
        "size_m": [size_m, size_m],
        "resolution_m": 0.02,
        "params": {
            "height_m": [0.02, 0.12],
            "feature_m": 0.15,
            "base": {"family": "bumps", "params": {"height_m": [0.05, 0.3], "period_m": 1.5}},
        },
    }
    (folder / "big.yaml").write_text(yaml.safe_dump(spec))
    return generate(folder / "big.yaml")


def patch_rate(hm, pred, geo, n: int, rng) -> tuple[float, int]:
    """Poses per second of the patch path (cut in blocks + classify) on n random known
    poses over all headings, and the number of known poses of the full map."""
    xs, ys = travmap.grid_xy(hm, 5)
    X, Y = np.meshgrid(xs, ys)
    known = 0
    picks = []
    for yaw in travmap.headings(32):
        ok = travmap.known(hm, X, Y, yaw, geo)
        known += int(ok.sum())
        idx = np.flatnonzero(ok)
        picks.append((yaw, idx[rng.choice(len(idx), min(len(idx), n // 32), replace=False)]))
    t0 = time.perf_counter()
    done = 0
    for yaw, idx in picks:
        travmap.classify_poses(hm, pred, geo, X.ravel()[idx], Y.ravel()[idx], yaw)
        done += len(idx)
    return done / (time.perf_counter() - t0), known


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size-m", type=float, default=32.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--model", help="a model file (default: untrained onepass)")
    ap.add_argument("--sample", type=int, default=3200, help="poses timed on the patch path")
    ap.add_argument("--baselines", default="microresnet7_se", help="other models' patch paths")
    ap.add_argument("--readme", help="Markdown file whose travmap_speed lines to rewrite")
    a = ap.parse_args()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line)
        lines.append(line)

    torch.set_num_threads(a.threads)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = time.perf_counter()
        hm = terrain(a.size_m, tmp)
        say(
            f"map {hm.shape[1]} x {hm.shape[0]} samples ({hm.size_m[0]:g} x {hm.size_m[1]:g} m)"
            f" built in {time.perf_counter() - t:.1f} s; load average {os.getloadavg()[0]:.1f}"
        )
        pred = predictor.load(a.model or model_file("onepass", tmp))
        geo = travmap.geometry_of(pred)
        area = hm.size_m[0] * hm.size_m[1]
        # Warm-up on a corner (first-call set-up of the convolution library).
        travmap.compute(type(hm)(hm.heights[:200, :200], hm.resolution), pred, 1, 5)
        tm = travmap.compute(hm, pred, 32, 5)
        known = int(np.isfinite(tm.probability).sum())
        say(
            f"one pass ({pred.name}): {tm.seconds:.1f} s for 32 headings x "
            f"{tm.probability.shape[1]} x {tm.probability.shape[2]} grid ({known:,} known "
            f"poses): {1000 * tm.seconds / area:.1f} ms per m^2 (paper ~{PAPER_MS_PER_M2:.0f})"
            f"; target <= 20 s"
        )
        rate, known_grid = patch_rate(hm, pred, geo, a.sample, rng)
        full = known_grid / rate
        say(
            f"patch path, same model: {rate:,.0f} poses/s on {a.sample} sampled poses -> "
            f"{full:,.0f} s for the map's {known_grid:,} known poses; one pass is "
            f"{full / tm.seconds:.0f}x faster ({1000 * full / area:.0f} ms per m^2)"
        )
        # Exactness on a sample: one-pass values against the patch path at the same poses.
        worst = 0.0
        for k in (0, 5, 13):
            yaw = tm.headings_rad[k]
            x, y, _, _ = travmap.lattice_poses(hm, geo, yaw, 5, pred.net.stride)
            ok = np.flatnonzero(np.isfinite(tm.probability[k]).ravel())
            sel = ok[rng.choice(len(ok), 300, replace=False)]
            p = travmap.classify_poses(hm, pred, geo, x.ravel()[sel], y.ravel()[sel], yaw)
            worst = max(worst, float(np.abs(p - tm.probability[k].ravel()[sel]).max()))
        say(f"one pass vs patches at the same poses (900 sampled): max |diff| {worst:.1e}")
        for name in filter(None, a.baselines.split(",")):
            other = predictor.load(model_file(name, tmp))
            rate, _ = patch_rate(hm, other, geo, a.sample, rng)
            say(
                f"patch path, {name}: {rate:,.0f} poses/s -> {known_grid / rate:,.0f} s for "
                f"the map ({1000 * known_grid / rate / area:.0f} ms per m^2)"
            )
    if a.readme:
        cmd = " ".join(["benchmarks/travmap_speed.py", *sys.argv[1:]])
        block = f"`{cmd}` on {datetime.date.today().isoformat()}, {os.cpu_count()} cores:\n\n"
        block += "\n".join(f"- {line}" for line in lines)
        put_file(a.readme, "travmap_speed", block)


if __name__ == "__main__":
    main()
