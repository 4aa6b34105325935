"""Simulation campaign speed: wall time on 2 cores, per-core real-time factor, overhead.

Runs real `krocktrav simulate` jobs (process start, terrain build and all) for a sample
of the default config's (map, seed) jobs, two at a time, and extrapolates to the whole
campaign. `--all` runs every job instead of a sample.

    .venv/bin/python benchmarks/campaign.py [--jobs-sample 6] [--all]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "workflow"))

from krocktrav import config as kconfig  # noqa: E402
from krocktrav.data import dataset  # noqa: E402
from krocktrav.data.poses import read_mcap  # noqa: E402
from krocktrav.world import terrain  # noqa: E402


def simulate(cfg: dict, name: str, seed: int, heights: Path, out: Path) -> tuple[float, float]:
    """Wall seconds of one job and the simulated seconds it ran."""
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "krocktrav",
            "simulate",
            "--config",
            json.dumps(cfg),
            "--map",
            name,
            "--heightmap",
            str(heights),
            "--seed",
            str(seed),
            "--out",
            str(out),
        ],
        check=True,
        cwd=ROOT,
        capture_output=True,
    )
    wall = time.perf_counter() - t0
    _, meta = read_mcap(out)
    return wall, sum(e["end_s"] for e in meta["episodes"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "config.yaml"))
    ap.add_argument("--jobs-sample", type=int, default=6)
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--processes", type=int, default=2)
    a = ap.parse_args()

    cfg = kconfig.load(a.config)
    maps = terrain.catalog(ROOT / cfg["maps_dir"])
    r = dataset.roles(list(maps), cfg["maps"], cfg["dataset"]["validation_by"])
    study = r["train"] + r["validation"] + r["test"]
    jobs = [(m, s) for m in study for s in cfg["simulation"]["seeds"]]
    jobs += [(cfg["maps"]["calibration"], s) for s in cfg["simulation"]["calibration_seeds"]]
    # A spread sample: every k-th job, so all families are represented.
    sample = jobs if a.all else jobs[:: max(1, len(jobs) // a.jobs_sample)][: a.jobs_sample]
    sim = cfg["simulation"]
    print(
        f"campaign: {len(jobs)} jobs x {sim['episodes_per_job']} episodes x "
        f"{sim['episode_s']} s = {len(jobs) * sim['episodes_per_job'] * sim['episode_s']:.0f}"
        f" simulated s (at most); timing {len(sample)} jobs, {a.processes} at a time"
    )

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        heights = {}
        for m in {m for m, _ in sample}:
            heights[m] = tmp / f"{m}.npy"
            terrain.build(
                str(maps[m].spec_path), maps[m].height_scale, str(heights[m]), str(tmp / f"{m}.png")
            )
        # Overhead alone: a job of one 1-step episode (process start, imports, terrain).
        tiny = {**cfg, "simulation": {**sim, "episodes_per_job": 1, "episode_s": 0.02}}
        m0 = sample[0][0]
        overhead = min(simulate(tiny, m0, 0, heights[m0], tmp / f"o{i}.mcap")[0] for i in range(2))
        t0 = time.perf_counter()
        with ThreadPoolExecutor(a.processes) as pool:
            results = list(
                pool.map(
                    lambda j: simulate(cfg, j[0], j[1], heights[j[0]], tmp / f"{j[0]}_{j[1]}.mcap"),
                    sample,
                )
            )
        wall = time.perf_counter() - t0
    job_wall = sum(w for w, _ in results)
    sim_s = sum(s for _, s in results)
    rtf = sim_s / job_wall
    per_job = job_wall / len(results)
    print(f"sample wall {wall:.1f} s on {a.processes} processes; {sim_s:.0f} simulated s")
    print(f"per-core real-time factor (incl. overhead): {rtf:.1f}x")
    print(
        f"per-job overhead (start + imports + terrain): {overhead:.2f} s = "
        f"{100 * overhead / per_job:.1f}% of a job's wall, "
        f"{100 * overhead / (sim_s / len(results)):.1f}% of its simulated time"
    )
    est = per_job * len(jobs) / a.processes
    print(
        f"campaign estimate on {a.processes} cores: {est / 60:.1f} min "
        f"({len(jobs)} jobs x {per_job:.1f} s / {a.processes})"
    )


if __name__ == "__main__":
    main()
