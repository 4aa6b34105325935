"""Test sets sized to rank, measured: a study before and after `configs/test-sets.yaml`.

    python benchmarks/sized_test_sets.py --base <study>/results --sized <same study>/results \
        [--docs docs/patches.md]

`--base` is a copy of the study's results before the overlay ran, `--sized` the results
after it (the overlay reruns only the test maps' new runs and what reads them). Per test
map: runs and the selected model's AUC [95% over runs] before and after; then the jobs the
overlay ran and their CPU-s per rule, from the benchmark files that are new or changed
(a job's CPU as Snakemake sampled it: benchmarks/stage_cost.py says what that misses).
`--docs` writes the table between `<!-- table:sized_test_sets -->` markers.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_tables import put_file  # noqa: E402

from krocktrav.learn.sizing import half_width, read_summary  # noqa: E402


def _maps(results: Path) -> dict[str, dict]:
    return {r["map"]: r for r in read_summary(results / "evaluation/summary.csv")}


def _auc(r: dict) -> tuple[str, float | None]:
    half = half_width(r)
    if half is None:
        return "one class", None
    return f"{float(r['auc']):.3f} [{float(r['auc_lo']):.3f}, {float(r['auc_hi']):.3f}]", half


def overlay_jobs(base: Path, sized: Path) -> dict[str, tuple[int, float]]:
    """Rule -> (jobs, CPU-s) of the benchmark files that the overlay wrote or rewrote."""
    out: dict[str, tuple[int, float]] = {}
    for f in sorted((sized / "benchmarks").rglob("*.tsv")):
        rel = f.relative_to(sized / "benchmarks")
        old = base / "benchmarks" / rel
        if old.exists() and old.read_bytes() == f.read_bytes():
            continue
        with open(f, newline="") as fh:
            rec = list(csv.DictReader(fh, delimiter="\t"))[-1]
        rule = rel.parts[0].removesuffix(".tsv")
        jobs, cpu = out.get(rule, (0, 0.0))
        out[rule] = (jobs + 1, cpu + float(rec["cpu_time"] or 0))
    return out


def table(base: Path, sized: Path, target: float = 0.03) -> str:
    before, after = _maps(base), _maps(sized)
    lines = [
        "| map | runs | AUC [95% over runs], default | runs | AUC [95% over runs], sized "
        "| half width |",
        "|---|---|---|---|---|---|",
    ]
    within = counted = 0
    for m, a in after.items():
        b = before.get(m, {})
        text_a, half = _auc(a)
        text_b = _auc(b)[0] if b else "-"
        if half is not None:
            counted += 1
            within += half <= target
        lines.append(
            f"| {m} | {b.get('runs', '-')} | {text_b} | {a['runs']} | {text_a} "
            f"| {'-' if half is None else f'+-{half:.3f}'} |"
        )
    runs_b = sum(int(r["runs"]) for r in before.values())
    runs_a = sum(int(r["runs"]) for r in after.values())
    jobs = overlay_jobs(base, sized)
    cost = ", ".join(f"{rule} {n} ({cpu:.0f})" for rule, (n, cpu) in sorted(jobs.items()))
    lines += [
        "",
        f"{within} of {counted} maps with both classes within +-{target} "
        f"({runs_a:,} runs against {runs_b:,}). The overlay's jobs (CPU-s from their "
        f"benchmark files): {sum(n for n, _ in jobs.values())} jobs, "
        f"{sum(c for _, c in jobs.values()):,.0f} CPU-s: {cost}.",
    ]
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", required=True, help="the study's results before the overlay")
    p.add_argument("--sized", required=True, help="the same study's results after it")
    p.add_argument("--docs", help="a Markdown file with table:sized_test_sets markers")
    a = p.parse_args()
    block = table(Path(a.base), Path(a.sized))
    if a.docs:
        put_file(a.docs, "sized_test_sets", block)
    print(block)


if __name__ == "__main__":
    main()
