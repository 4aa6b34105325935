"""What a study's stages cost: CPU seconds, wall seconds and jobs per rule, from the
`benchmark:` tables every rule writes (results/benchmarks/<rule>/...tsv), and the
start-up cost of the jobs: per rule, a process that imports what its command's handler
imports and exits, times the rule's jobs (a floor: imports inside the stage's functions
come on top).

    python benchmarks/stage_cost.py --results results [--startups 5]

Snakemake samples a job's CPU time (psutil: every 0.5 s over a job's first 15 s, then every
30 s), so a job shorter than half a second reads 0 CPU seconds, and the CPU after a job's
last sample is missed: for short jobs their wall time is the honest figure. Run it on a study
that ran on an otherwise idle machine; the table says the load it saw (mean_load).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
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


def rule_commands(rules_dir: Path) -> dict[str, str]:
    """Rule name -> the krocktrav command it runs (its `code("<command>")` input)."""
    out: dict[str, str] = {}
    for f in sorted(rules_dir.glob("*.smk")):
        rule = None
        for line in f.read_text().splitlines():
            m = re.match(r"\s*(?:local)?rule (\w+):", line)
            rule = m.group(1) if m else rule
            m = re.search(r'code\("([\w-]+)"\)', line)
            if m and rule:
                out.setdefault(rule, m.group(1))
    return out


def import_cpu_s(command: str, n: int) -> float:
    """CPU seconds (best of n) of a process that imports what `krocktrav <command>`'s
    handler imports, and exits: the start-up floor of one of its jobs (imports made later,
    inside the stage's functions, come on top)."""
    import resource

    from krocktrav import deps

    imports = "".join(f"import {m}\n" for m in deps.handler_imports(command))
    code = "import krocktrav.cli\n" + imports
    best = float("inf")
    for _ in range(n):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best = min(best, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return best


def startup_table(rows: list[dict], n: int) -> list[dict]:
    """Per rule of `stage_table`'s rows, most jobs first: its command, the import CPU
    seconds of one job and times its jobs."""
    commands = rule_commands(Path(__file__).resolve().parents[1] / "workflow/rules")
    out, per_command = [], {}  # rules that run one command (train: 4 rules) time it once
    for r in sorted(rows, key=lambda r: -r["jobs"]):
        if r["rule"] in commands:
            command = commands[r["rule"]]
            if command not in per_command:
                per_command[command] = import_cpu_s(command, n)
            per = per_command[command]
            out.append(
                {
                    "rule": r["rule"],
                    "command": commands[r["rule"]],
                    "jobs": r["jobs"],
                    "per_job_s": per,
                    "cpu_s": per * r["jobs"],
                }
            )
    return out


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
    p.add_argument(
        "--startup-json",
        help="write only the per-rule start-up floor (best of --startups) to this JSON file",
    )
    a = p.parse_args()
    rows = stage_table(Path(a.results))
    if a.startup_json:
        Path(a.startup_json).write_text(json.dumps(startup_table(rows, a.startups)))
        return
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
            f"\nstart-up of the command line (`krocktrav --help`): {wall:.2f} s wall (best "
            f"of {a.startups}), {cpu:.2f} CPU s; x {jobs} jobs = {cpu * jobs:.0f} CPU s"
        )
        print("\n| rule | command | jobs | import CPU s per job | x jobs |")
        print("|---|---|---|---|---|")
        startups = startup_table(rows, a.startups)
        for r in startups:
            print(
                f"| {r['rule']} | {r['command']} | {r['jobs']} | {r['per_job_s']:.2f} "
                f"| {r['cpu_s']:.0f} |"
            )
        total = sum(r["cpu_s"] for r in startups)
        cpu_all = sum(r["cpu_s"] for r in rows)
        print(
            f"\nstart-up floor (each job's imports): {total:.0f} CPU s, "
            f"{total / cpu_all:.0%} of the jobs' {cpu_all:.0f} CPU s"
        )


if __name__ == "__main__":
    main()
