"""Record a timed fresh-clone study (benchmarks/fresh_clone.sh) in
results/benchmarks/fresh_clone.json: install and study seconds, date, commit, cores and
the load average before it began, the study's whole CPU (Snakemake and every job), the
small config's time and the test command's (its time, exit status and pytest's last
line)."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import subprocess
from pathlib import Path

from krocktrav.files import write_json


def times_cpu_s(line: str) -> float:
    """User plus system seconds of a line of bash's `times` ('0m12.5s 1m3.25s')."""
    parts = re.findall(r"(\d+)m([\d.]+)s", line)
    if len(parts) != 2:
        raise ValueError(f"not a line of bash's `times` (user and system): {line!r}")
    return sum(int(m) * 60 + float(s) for m, s in parts)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--update",
        action="store_true",
        help="change only the given figures of the existing record (a rerun of the tests)",
    )
    p.add_argument("--install-s", type=int)
    p.add_argument("--study-s", type=int)
    p.add_argument("--load-before")
    p.add_argument("--cpu-before", help="`times`' children line before the study")
    p.add_argument("--cpu-after", help="... and after it")
    p.add_argument("--snakemake-cpu-s", type=float, help="Snakemake's own CPU (own_cpu.py)")
    p.add_argument("--small-s", type=int, help="the small config's study, seconds")
    p.add_argument("--small-jobs", type=int, help="... and its jobs")
    p.add_argument("--tests-s", type=int, help="the README's test command, seconds")
    p.add_argument("--tests-rc", type=int, help="... its exit status")
    p.add_argument("--tests-line", help="... and pytest's summary line")
    p.add_argument("--tests-commit", help="... and the commit it ran (default: the study's)")
    p.add_argument("--startup-json", help="stage_cost.py's start-up floor, just after the study")
    p.add_argument("--results", default="results")
    p.add_argument("--date", default=datetime.date.today().isoformat())
    a = p.parse_args()
    if not a.update and None in (a.install_s, a.study_s, a.load_before):
        p.error("--install-s, --study-s and --load-before are required (or --update)")
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    out = Path(a.results) / "benchmarks/fresh_clone.json"
    if a.update:
        rec = json.loads(out.read_text())
    else:
        rec = {
            "install_s": a.install_s,
            "study_s": a.study_s,
            "date": a.date,
            "commit": commit,
            "cpus": os.cpu_count(),
            "load_before": a.load_before,
        }
    if a.cpu_before and a.cpu_after:
        rec["study_cpu_s"] = round(times_cpu_s(a.cpu_after) - times_cpu_s(a.cpu_before), 1)
    for key in ("snakemake_cpu_s", "small_s", "small_jobs", "tests_s", "tests_rc"):
        if getattr(a, key) is not None:
            rec[key] = getattr(a, key)
    if a.startup_json:
        rec["startup"] = json.loads(Path(a.startup_json).read_text())
    if a.tests_line:
        rec["tests_line"] = a.tests_line.strip("= ")
    if a.tests_s is not None:
        rec["tests_commit"] = a.tests_commit or rec["commit"]
    write_json(out, rec)
    print(json.dumps(rec))


if __name__ == "__main__":
    main()
