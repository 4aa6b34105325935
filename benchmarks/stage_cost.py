"""What a study's stages cost: CPU seconds, wall seconds and jobs per rule, from the
`benchmark:` tables every rule writes (results/benchmarks/<rule>/...tsv), and the
start-up cost of one job (a `krocktrav` process that imports its command and exits).

    python benchmarks/stage_cost.py --results results [--startups 5]

Snakemake samples a job's CPU time (psutil, about once a second), so jobs shorter than a
second read as 0 CPU seconds: their wall time is the honest figure. Run it on a study
that ran on an otherwise idle machine; the table says the load it saw (mean_load).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import time
from pathlib import Path


def stage_table(results: Path) -> list[dict]:
    rows: dict[str, dict] = {}
    for f in sorted((results / "benchmarks").rglob("*.tsv")):
        rule = f.relative_to(results / "benchmarks").parts[0].removesuffix(".tsv")
        with open(f, newline="") as fh:
            recs = list(csv.DictReader(fh, delimiter="\t"))
        if not recs:
            continue
        r = recs[-1]
        row = rows.setdefault(
            rule, {"rule": rule, "jobs": 0, "wall_s": 0.0, "cpu_s": 0.0, "load": 0.0}
        )
        row["jobs"] += 1
        row["wall_s"] += float(r["s"])
        row["cpu_s"] += float(r["cpu_time"])
        row["load"] += float(r["mean_load"])
    for row in rows.values():
        row["load"] /= row["jobs"]
    return sorted(rows.values(), key=lambda r: -r["wall_s"])


def startup_s(n: int) -> tuple[float, float]:
    """Wall and CPU seconds of `krocktrav --help` (imports the CLI, parses, exits)."""
    import resource

    walls = []
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "krocktrav", "--help"], check=True, capture_output=True
        )
        walls.append(time.perf_counter() - t0)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime) / n
    return min(walls), cpu


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results")
    p.add_argument("--startups", type=int, default=5)
    a = p.parse_args()
    rows = stage_table(Path(a.results))
    print("| rule | jobs | wall s | CPU s | wall s / job | mean load % |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['rule']} | {r['jobs']} | {r['wall_s']:.0f} | {r['cpu_s']:.0f} "
            f"| {r['wall_s'] / r['jobs']:.1f} | {r['load']:.0f} |"
        )
    jobs = sum(r["jobs"] for r in rows)
    print(
        f"| total | {jobs} | {sum(r['wall_s'] for r in rows):.0f} "
        f"| {sum(r['cpu_s'] for r in rows):.0f} | | |"
    )
    if a.startups:
        wall, cpu = startup_s(a.startups)
        print(
            f"\nstart-up of one job (`krocktrav --help`): {wall:.2f} s wall (best of "
            f"{a.startups}), {cpu:.2f} CPU s; x {jobs} jobs = {cpu * jobs:.0f} CPU s"
        )


if __name__ == "__main__":
    main()
