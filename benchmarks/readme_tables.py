"""The result tables of README.md and the docs, written from a study's results.

Each table sits between `<!-- table:NAME -->` and `<!-- /table:NAME -->` in the files
named; the command replaces what is between the markers and nothing else, so no number
in them is typed by hand.

    python benchmarks/readme_tables.py --results results README.md docs/*.md
    python benchmarks/readme_tables.py --results results --print    # to the terminal
    python benchmarks/readme_tables.py --results results --figures docs/img README.md docs/*.md

Tables: `models` (every model on the test maps, results/evaluation/models.csv with the
sweep's validation), `maps` (the selected model per test map, evaluation/summary.csv,
with the oracle's AUC beside), `oracle` (the simulator's ceiling, oracle/summary.csv),
`ensemble` (the ensemble's means, evaluation/summary.json), `selection`
(models/selected.json), `navigation` (plan/summary.json over all maps, and
the paired differences), `navigation_maps` (the same per map), and the docs' figures of
`doc_tables.py` (footprint, steady, heading, spawns, test_sets, onepass).

`--figures DIR` copies the study's figures that README.md and the docs show (FIGURES)
into DIR, each written atomically, and names any the study does not have.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import doc_tables  # noqa: E402
from doc_tables import TABLES as DOC_TABLES  # noqa: E402
from plan_trials import table as navigation_table  # noqa: E402


def _f(v, d: int = 3) -> str:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return "-"
    return "-" if math.isnan(x) else f"{x:.{d}f}"


def _int(v) -> str:
    """An integer column that a row with NaN made float in the CSV ("1.0" -> "1")."""
    return str(int(float(v)))


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _calibration(r: dict) -> str:
    """The method chosen on validation and its T and b (studies before it: a temperature)."""
    method = r.get("calibration") or "temperature"
    t, b = float(r.get("temperature") or 1.0), float(r.get("bias") or 0.0)
    return {"none": "none", "temperature": f"temperature (T {t:.2f})"}.get(
        method, f"{method} (T {t:.2f}, b {b:+.2f})"
    )


def _paired(r: dict) -> str:
    """The model's mean test AUC minus the selected one's, with its paired interval."""
    if r["selected"] == "True" or not r.get("paired_auc_minus_selected"):
        return "-"  # the selected model itself, or a study from before the column
    d, lo, hi = (float(r[f"paired_auc_minus_selected{k}"]) for k in ("", "_lo", "_hi"))
    return f"{_signed(d)} [{_signed(lo)}, {_signed(hi)}]"


def _signed(x: float) -> str:
    return f"{x:+.3f}".replace("-0.000", "+0.000")  # no sign on a rounded zero


def models(results: Path) -> str:
    rows = _rows(results / "evaluation/models.csv")
    n = rows[0]["test_maps_in_mean"]
    out = [
        f"Every model on the test maps (`results/evaluation/models.csv`), the mean test AUC "
        f"over {n} maps (`test_maps_in_mean`) with its 95% interval, and minus the selected "
        "model's, paired (the same resamples of each map's runs score every model):",
        "",
        "| model (point) | lr, seed | validation AUC | mean test AUC [95%] "
        "| minus selected [95%] | real_jacksboro AUC "
        "| test ECE | calibration (on validation) | parameters | train s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    trained = [r for r in rows if r["model_name"] != "ensemble"]
    for r in trained:
        name = r["model_name"]
        frac = float(r["train_fraction"])
        tag = f"{name}, {frac:.0%} of runs" if frac < 1 else name
        tag += ", selected" if r["selected"] == "True" else ""
        lr = "-" if r["model"] == "hog_rf" else r["lr"]
        out.append(
            f"| {r['model']} ({tag}) | {lr}, {_int(r['seed'])} | {_f(r['val_auc'])} "
            f"| {_f(r['test_auc_mean'])} "
            f"[{_f(r['test_auc_mean_lo'])}, {_f(r['test_auc_mean_hi'])}] "
            f"| {_paired(r)} "
            f"| {_f(r.get('auc_real_jacksboro'))} | {_f(r['test_ece_mean'])} "
            f"| {_calibration(r)} "
            f"| {int(float(r['parameters'])):,} | {float(r['train_s']):.0f} |"
        )
    for r in rows:
        if r["model_name"] != "ensemble":
            continue
        # Member 0 and the ens<k>: their parameters and training time.
        head = json.loads((results / "evaluation/summary.json").read_text())
        base = head.get("ensemble_base", head["selected"])  # studies before 4e366b0
        members = [t for t in trained if t["model_name"] == base or t["model_name"][:3] == "ens"]
        seeds = ", ".join(sorted((_int(t["seed"]) for t in members), key=int))
        out.append(
            f"| {r['model']} (mean probability) | seeds {seeds} | - "
            f"| {_f(r['test_auc_mean'])} "
            f"[{_f(r['test_auc_mean_lo'])}, {_f(r['test_auc_mean_hi'])}] "
            f"| {_paired(r)} "
            f"| {_f(r.get('auc_real_jacksboro'))} | {_f(r['test_ece_mean'])} "
            "| its members' "
            f"| {sum(int(float(t['parameters'])) for t in members):,} "
            f"| {sum(float(t['train_s']) for t in members):.0f} |"
        )
    return "\n".join(out)


def ensemble(results: Path) -> str:
    """The ensemble against the selected model, and what its spread knows of its errors."""
    head = json.loads((results / "evaluation/summary.json").read_text())
    if "ensemble_members" not in head:
        return "This study trained no ensemble (`train.ensemble.members: 1`)."
    return (
        f"The ensemble of {head['ensemble_members']} "
        f"(`{head.get('ensemble_base', head['selected'])}` and its "
        f"configuration on {head['ensemble_members'] - 1} more seeds, probabilities "
        f"averaged): mean test AUC {_f(head['ensemble_test_auc_mean'])} "
        f"[{_f(head['ensemble_test_auc_mean_lo'])}, {_f(head['ensemble_test_auc_mean_hi'])}] "
        f"against the selected `{head['selected']}`'s {_f(head['test_auc_mean'])}, ECE "
        f"{_f(head['ensemble_test_ece_mean'])} against {_f(head['test_ece_mean'])}. Its "
        f"spread (the members' standard deviation, {_f(head['ensemble_test_spread_mean_mean'])}"
        f" on average) ranks the samples it gets wrong above those it gets right with a mean "
        f"AUC of {_f(head['ensemble_test_spread_error_auc_mean'])} over the maps (0.5: the "
        f"spread would say nothing of where it errs); the mean probability's own closeness "
        f"to the threshold ranks them with {_f(head.get('ensemble_test_margin_error_auc_mean'))}."
    )


def _oracle_rows(results: Path) -> dict[str, dict]:
    """oracle/summary.csv by map ({} when the study ran no oracle stage)."""
    path = results / "oracle/summary.csv"
    return {r["map"]: r for r in _rows(path)} if path.exists() else {}


def _ci(r: dict, key: str) -> str:
    return f"{_f(r[key])} [{_f(r[key + '_lo'])}, {_f(r[key + '_hi'])}]"


def maps(results: Path) -> str:
    rows = _rows(results / "evaluation/summary.csv")
    oracle = _oracle_rows(results)
    extra = " oracle / network on its labels |" if oracle else ""
    out = [
        "| map | runs | samples | traversable | AUC [95% over runs] | accuracy (majority) "
        f"| ECE before -> after (floor) |{extra}",
        "|---|---|---|---|---|---|---|" + "---|" * bool(oracle),
    ]
    for r in rows:
        auc = (
            "one class"
            if r["single_class"] == "True"
            else f"{_f(r['auc'])} [{_f(r['auc_lo'])}, {_f(r['auc_hi'])}]"
        )
        o = oracle.get(r["map"])
        cell = ""
        if oracle:
            cell = (
                " - |"
                if o is None or o["single_class"] == "True"
                else (f" {_f(o['oracle_auc'])} / {_f(o['network_auc'])} |")
            )
        out.append(
            f"| {r['map']} | {r['runs']} | {r['samples']} | {_f(r['traversable_fraction'], 2)} "
            f"| {auc} | {_f(r['accuracy'])} ({_f(r['majority_accuracy'])}) "
            f"| {_f(r['ece_before'])} -> {_f(r['ece'])} ({_f(r.get('ece_floor'))}) |{cell}"
        )
    return "\n".join(out)


def oracle(results: Path) -> str:
    """The oracle stage per test map and pooled (oracle/summary.csv, learn.ceiling)."""
    rows = _oracle_rows(results)
    if not rows:
        return "This study ran no oracle stage (`oracle.poses_per_map: 0`)."
    head = json.loads((results / "oracle/summary.json").read_text())
    first = next(iter(rows.values()))
    out = [
        f"{first['poses']} poses per test map, each simulated {first['repeats']} more times "
        f"by the {head['protocol']} protocol (`results/oracle/summary.csv`); over the "
        f"{head['maps_in_mean']} maps whose repeats "
        f"have both labels, the mean AUC of the oracle is {_f(head['oracle_auc_mean'])} and "
        f"of the selected network `{head['point']}` on the same labels "
        f"{_f(head['network_auc_mean'])}:",
        "",
        "| map | repeatability | repeat = campaign | oracle AUC [95%] | network AUC [95%] "
        "| oracle minus network [95%] | campaign labels: oracle / network AUC |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        one = r["single_class"] == "True"
        cells = (
            ["one label", "-", "-"]
            if one
            else [_ci(r, "oracle_auc"), _ci(r, "network_auc"), _ci(r, "gap")]
        )
        camp = f"{_f(r.get('oracle_campaign_auc'))} / {_f(r.get('network_campaign_auc'))}"
        label = "all (pooled)" if name == "all" else name
        out.append(
            f"| {label} | {_f(r['repeatability'], 2)} | {_f(r['campaign_agreement'], 2)} "
            f"| {' | '.join(cells)} | {camp} |"
        )
    return "\n".join(out)


def selection(results: Path) -> str:
    s = json.loads((results / "models/selected.json").read_text())
    cands = sorted(s["candidates"].items(), key=lambda kv: -kv[1])
    best = cands[0]
    tie = "a tie" if s.get("tie") else "not a tie"
    listed = ", ".join(f"{p} {v:.3f}" for p, v in cands)
    return (
        f"Selected: `{best[0]}` ({s['configuration']['model']}, validation AUC {best[1]:.3f}); "
        f"ahead of the next by {s['gap']:.4f}, {tie} by the seed spread "
        f"(`results/models/selected.json`). Validation AUC of every point: {listed}."
    )


def navigation(results: Path, per_map: bool) -> str:
    summary = json.loads((results / "plan/summary.json").read_text())
    text = navigation_table(summary).splitlines()
    if not per_map:
        keep = [
            ln for ln in text if not ln.startswith("| ") or "| all |" in ln or "| method |" in ln
        ]
        return "\n".join(keep)
    return "\n".join(text)


TABLES = {
    "models": models,
    "maps": maps,
    "oracle": oracle,
    "ensemble": ensemble,
    "selection": selection,
    "navigation": lambda r: navigation(r, per_map=False),
    "navigation_maps": lambda r: navigation(r, per_map=True),
    **DOC_TABLES,
}


MARKED = re.compile(r"<!-- table:(\w+) -->.*?<!-- /table:\1 -->", re.S)


def put(text: str, tables: dict[str, str]) -> tuple[str, list[str]]:
    """Replace what is between each named table's markers; leave other tables alone."""
    done = []

    def sub(m: re.Match) -> str:
        name = m.group(1)
        if name not in tables:
            return m.group(0)
        done.append(name)
        return f"<!-- table:{name} -->\n{tables[name]}\n<!-- /table:{name} -->"

    return MARKED.sub(sub, text), done


def put_file(path: str | Path, name: str, block: str) -> None:
    """Write `block` between table `name`'s markers in the Markdown file `path` (a
    benchmark's --readme or --docs); an error naming the file if it has no such markers."""
    path = Path(path)
    text, done = put(path.read_text(), {name: block})
    if not done:
        raise SystemExit(f"{path}: no <!-- table:{name} --> markers to fill")
    path.write_text(text)


# docs/img/<name>: the study's file it is a copy of (relative to the results folder).
FIGURES = {
    "travmap_real_jacksboro.png": "travmap/real_jacksboro/min.png",
    "gradcam.png": "figures/explain/confident_not_traversable.png",
    "probe_agreement.png": "figures/probe/agreement.png",
    "plan_paths.png": "plan/eval_walls_01/paths.png",
    "plan_reliability.png": "plan/reliability.png",
    "plan_walk.gif": "plan/walk.gif",
}


def copy_figures(results: Path, out: Path) -> tuple[list[str], list[str]]:
    """Copy FIGURES from `results` into `out`; the names copied and the sources missing."""
    out.mkdir(parents=True, exist_ok=True)
    copied, missing = [], []
    for name, rel in FIGURES.items():
        src = results / rel
        if not src.is_file():
            missing.append(str(src))
            continue
        tmp = out / f".{name}.tmp"
        shutil.copyfile(src, tmp)
        os.replace(tmp, out / name)
        copied.append(name)
    return copied, missing


def fill(text: str, results: Path) -> tuple[str, list[str]]:
    names = {m.group(1) for m in MARKED.finditer(text)} & TABLES.keys()
    return put(text, {name: TABLES[name](results) for name in names})


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results")
    p.add_argument("--print", action="store_true", help="print every table instead")
    p.add_argument(
        "--startup-repeats",
        type=int,
        default=doc_tables.STARTUP_REPEATS,
        help="imports timed per command for the start-up floor, best of N (default 3)",
    )
    p.add_argument("--figures", help="copy the study's figures (FIGURES) into this folder")
    p.add_argument("files", nargs="*", help="Markdown files with table markers")
    a = p.parse_args()
    doc_tables.STARTUP_REPEATS = a.startup_repeats
    results = Path(a.results)
    if a.print:
        for name, fn in TABLES.items():
            print(f"## {name}\n\n{fn(results)}\n")
        return
    for f in a.files:
        path = Path(f)
        new, done = fill(path.read_text(), results)
        path.write_text(new)
        print(f"{f}: {', '.join(done) or 'no table markers'}")
    if a.figures:
        copied, missing = copy_figures(results, Path(a.figures))
        print(f"{a.figures}: {', '.join(copied) or 'no figures'}")
        for m in missing:
            print(f"{m}: missing, not copied", file=sys.stderr)


if __name__ == "__main__":
    main()
