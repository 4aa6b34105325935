"""Test sets sized to rank: the simulation jobs each test map needs for its AUC's 95 %
interval over runs to be at most a target half width.

The interval (`learn.metrics.bootstrap_interval`) resamples whole runs, so it narrows
about as 1 / sqrt(runs): a map whose interval has half width h over n runs needs about
n (h / target)^2 runs. A map's jobs scale with the runs it has per job (a run that gave
no sample is in no interval), times a margin for the noise of h itself (measured over
~50 runs, h is uncertain by some 10-20 %). A map holding one class has no AUC to narrow:
it keeps its jobs.

`krocktrav size-test-sets` reads a study's `evaluation/summary.csv` (the selected model
per test map) and the config it ran with, and writes the overlay whose
`simulation.test_seeds` gives every test map its jobs (its seeds kept, new ones added):
run the study with it, and size again from that study where a map still misses.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import yaml

from krocktrav import config as kconfig
from krocktrav.errors import DataError
from krocktrav.files import atomic_path

SUMMARY_COLUMNS = {"map", "runs", "auc_lo", "auc_hi", "single_class"}


def runs_for(runs: int, half_width: float, target: float) -> int:
    """Runs for a half width of `target`, from `half_width` over `runs` (never fewer)."""
    return max(runs, math.ceil(runs * (half_width / target) ** 2))


def jobs_for(jobs: int, half_width: float, target: float, margin: float = 1.0) -> int:
    """Jobs for a half width of `target`: the jobs scale with the runs, times the margin
    where the map misses the target (a map within it keeps its jobs)."""
    if half_width <= target:
        return jobs
    return max(jobs, math.ceil(jobs * margin * (half_width / target) ** 2 - 1e-9))


def half_width(row: dict) -> float | None:
    """A summary row's AUC half width (half its 95 % interval); None for a map holding one
    class (no AUC)."""
    if row["single_class"] == "True" or not row["auc_lo"]:
        return None
    return (float(row["auc_hi"]) - float(row["auc_lo"])) / 2


def _more_seeds(seeds: list[int], n: int) -> list[int]:
    """`seeds` and the smallest unused ones after them, n in all (the old runs are kept)."""
    out, used, s = list(seeds), set(seeds), 0
    while len(out) < n:
        if s not in used:
            out.append(s)
        s += 1
    return out


def read_summary(path: str | Path) -> list[dict]:
    """The rows of an evaluation/summary.csv, checked for the columns sizing reads."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    missing = SUMMARY_COLUMNS - set(rows[0] if rows else {})
    if missing:
        raise DataError(f"{path}: no columns {sorted(missing)} (an evaluation/summary.csv?)")
    return rows


def sized_seeds(rows: list[dict], sim: dict, target: float, margin: float = 1.0) -> dict:
    """Per test map of the summary: its seeds for a half width of `target`, and why."""
    if not 0 < target < 0.5:
        raise DataError(f"half width {target}: expected a number in (0, 0.5)")
    if margin < 1:
        raise DataError(f"margin {margin}: expected at least 1")
    out = {}
    for r in rows:
        seeds = kconfig.test_seeds(sim, r["map"])
        half = half_width(r)
        if half is None:
            out[r["map"]] = {"seeds": list(seeds), "half_width": None}
            continue
        n = jobs_for(len(seeds), half, target, margin)
        out[r["map"]] = {"seeds": _more_seeds(seeds, n), "half_width": half, "runs": int(r["runs"])}
    return out


def overlay(sized: dict, source: str, target: float, margin: float, use: str) -> str:
    """The YAML overlay, with a comment that says where its numbers come from."""
    head = [
        f"# Test sets sized to rank: written by `krocktrav size-test-sets` from {source}",
        f"# (half width +-{target}, margin {margin}). Use: {use}",
        "# Per map: its runs and AUC half width in that study -> its simulation jobs.",
    ]
    for m, v in sized.items():
        got = (
            "one class, no AUC"
            if v["half_width"] is None
            else (f"{v['runs']} runs, +-{v['half_width']:.3f}")
        )
        n = len(v["seeds"])
        head.append(f"#   {m}: {got} -> {n} job{'s' if n != 1 else ''}")
    body = {"simulation": {"test_seeds": {m: v["seeds"] for m, v in sized.items()}}}
    return "\n".join(head) + "\n" + yaml.safe_dump(body, default_flow_style=None, sort_keys=False)


def run(summary: str, configs: list[str], out: str, target: float, margin: float) -> dict:
    """`krocktrav size-test-sets`: write the overlay; return the sizing per map."""
    sim = kconfig.load_files(configs)["simulation"]
    sized = sized_seeds(read_summary(summary), sim, target, margin)
    files = [c for c in configs if Path(c).resolve() != Path(out).resolve()] + [out]
    use = f"snakemake --cores all --configfile {' '.join(files)}"
    with atomic_path(out) as tmp:
        Path(tmp).write_text(overlay(sized, summary, target, margin, use))
    return sized
