"""The figures of docs/patches.md and docs/travmap.md, written from a study's results.

`readme_tables.py` fills them like the README's tables (between `<!-- table:NAME -->`
markers); this module only computes them:

- `footprint`: what the body covers and the patch it gives (`calibration.json`,
  `dataset/geometry.json`);
- `steady`: the steady start and the calibrated advancement (`calibration.json`), and
  the ramp-in on the calibration map (its pose tables);
- `heading`: the spread of the pose yaw and of the stride-averaged heading against the
  direction of travel (pose tables of the calibration and study maps);
- `spawns`: per map with flat spawns, the episodes that start tilted or flip while
  settling (MCAP metadata and pose tables);
- `test_sets`: per test map, the selected model's AUC interval and the runs that
  would make it +-0.03 (`evaluation/summary.csv`);
- `onepass`: the one-pass network beside the other models (`evaluation/models.csv`);
- `validation`: the selected model by held-out runs and, when `configs/
  validation_by_maps.yaml` was run (its results in `<results>/validation_by_maps`), by
  held-out maps.
"""

from __future__ import annotations

import csv
import json
import math
import re
from pathlib import Path

import label_figures as lf
import numpy as np

from krocktrav.data.advancement import tilt
from krocktrav.learn.sizing import half_width, runs_for

TARGET_HALF_WIDTH = 0.03
TILTED_RAD = 0.3


def _json(results: Path, name: str) -> dict:
    return json.loads((results / name).read_text())


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _roles(results: Path) -> dict:
    return _json(results, "dataset/card.json")["roles"]


def footprint(results: Path) -> str:
    cal = _json(results, "calibration.json")
    f, g = cal["footprint"], _json(results, "dataset/geometry.json")
    flat = (
        f"On this study (`calibration.json` `footprint`, `dataset/geometry.json`): over "
        f"{f['measured_s']:.2f} s of steady walking on a plane the body reaches "
        f"**{f['behind_m']:.3f} m** behind the pose (`{f['rearmost_link']}`; 95th "
        f"percentile over samples {f['behind_p95_m']:.3f} m), {f['ahead_m']:.3f} m ahead "
        f"(`{f['foremost_link']}`), {f['left_m']:.3f} m to the left and {f['right_m']:.3f} m "
        f"to the right; with the {cal['window_s']:g} s window and the calibrated p99 "
        f"advancement ({cal['max_advancement_m']:.3f} m) that is "
        f"{f['behind_m']:.3f} m behind and {f['ahead_m'] + cal['max_advancement_m']:.3f} m "
        f"ahead."
    )
    t = g.get("terrain_footprint") or {}
    if t.get("quantile") is None:
        return flat + (
            f" The patch is **{g['pixels']} x {g['pixels']} px** at {g['resolution_m']:g} m: "
            f"{g['behind_m']:.2f} m behind the pose and {g['ahead_m']:.2f} m ahead (the "
            f"flat-ground footprint only: `footprint.quantile` is null)."
        )
    return flat + (
        f" On the training maps (`footprint.json`, {t['samples']:,} windows) "
        f"{100 * t['quantile']:g}% of the windows keep the body within "
        f"**{t['behind_m']:.3f} m** behind, {t['ahead_m']:.3f} m ahead and "
        f"{t['side_m']:.3f} m to the side (largest: {t['behind_max_m']:.3f}, "
        f"{t['ahead_max_m']:.3f}, {t['side_max_m']:.3f} m). The patch covers the farther "
        f"of the two: **{g['pixels']} x {g['pixels']} px** at {g['resolution_m']:g} m, "
        f"{g['behind_m']:.2f} m behind the pose, {g['ahead_m']:.2f} m ahead and "
        f"{(g['pixels'] - 1) / 2 * g['resolution_m']:.2f} m to either side."
    )


def steady(results: Path) -> str:
    cal = _json(results, "calibration.json")
    s = cal["steady"]
    flat = cal["map"]
    rows = [
        f"{f'{lo:g}-{hi:g} s' if math.isfinite(hi) else f'from {lo:g} s'} {mean:.3f} m"
        for lo, hi, mean, _ in lf.ramp_in(
            lf.poses(results, [flat]), cal["window_s"], cal["heading_window_s"]
        )
    ]
    return (
        f"On this study: the steady start is **{cal['steady_start_s']:.2f} s** (median over "
        f"the {s['episodes']} episodes of the calibration map `{flat}` "
        f"{s['steady_start_median_s']:.2f} s; steady speed {s['steady_speed_m_s']:.3f} m/s), "
        f"and the calibrated mean advancement over {cal['window_s']:g} s is "
        f"{cal['mean_advancement_m']:.3f} m (p99 {cal['max_advancement_m']:.3f} m). Mean "
        f"advancement of the calibration map's windows by start time: {'; '.join(rows)}."
    )


def heading_spread(results: Path) -> str:
    cal = _json(results, "calibration.json")
    roles = _roles(results)
    study = roles["train"] + roles["validation"] + roles["test"]
    start = cal["steady_start_s"]
    flat = lf.heading_spread(lf.poses(results, [cal["map"]]), start)
    maps = lf.heading_spread(lf.poses(results, study), start, 0.3)
    return (
        f"On this study, against the stride-centred direction of travel (poses from the "
        f"steady start on): on flat ground the pose yaw has a "
        f"{flat['yaw_std_deg']:.1f} deg std ({flat['yaw_5hz_step_std_deg']:.1f} deg from "
        f"one 5 Hz sample to the next) and the stride-averaged heading "
        f"{flat['heading_std_deg']:.1f} deg ({flat['heading_5hz_step_std_deg']:.2f} deg); on "
        f"the study maps, where the robot also turns and slips, the heading has a robust "
        f"std of {maps['heading_robust_std_deg']:.1f} deg (strides of at least 0.3 m) "
        f"against {maps['yaw_robust_std_deg']:.1f} deg for the pose yaw."
    )


def spawns(results: Path) -> str:
    ep = lf.episodes(results)
    flat = sorted(ep.loc[ep["spawn"] == "flat", "map"].unique())
    if not flat:
        return "No map of this study spawns on flat ground."
    df = lf.poses(results, flat)
    settle = ep.groupby("map")["settle_s"].first()
    out = [
        f"On this study (pose at the end of the settle; tilted: more than {TILTED_RAD} rad):",
        "",
        "| map | episodes | tilted at the end of the settle | flipped while settling |",
        "|---|---|---|---|",
    ]
    for m in flat:
        e = ep[ep["map"] == m]
        d = df[(df["map"] == m) & np.isclose(df["t"], settle[m])]
        tilted = int((tilt(d) > TILTED_RAD).sum())
        flips = int(((e["end_reason"] == "flipped") & (e["end_s"] <= settle[m])).sum())
        out.append(f"| {m} | {len(e)} | {tilted} ({tilted / len(e):.0%}) | {flips} |")
    return "\n".join(out)


def test_sets(results: Path) -> str:
    rows = [r for r in _csv(results / "evaluation/summary.csv") if half_width(r) is not None]
    out = [
        f"On this study, the selected model (`evaluation/summary.csv`; runs for "
        f"+-{TARGET_HALF_WIDTH}: the runs x (half width / {TARGET_HALF_WIDTH})^2, as the "
        "half width shrinks about as 1 / sqrt(runs)):",
        "",
        "| map | runs | AUC [95% over runs] | half width | runs for +-0.03 |",
        "|---|---|---|---|---|",
    ]
    need = []
    for r in rows:
        lo, hi, runs = float(r["auc_lo"]), float(r["auc_hi"]), int(r["runs"])
        half = half_width(r)
        need.append(runs_for(runs, half, TARGET_HALF_WIDTH))
        out.append(
            f"| {r['map']} | {runs} | {float(r['auc']):.3f} [{lo:.3f}, {hi:.3f}] "
            f"| +-{half:.3f} | {need[-1]} |"
        )
    runs = sum(int(r["runs"]) for r in rows)
    out += [
        "",
        f"In all {sum(need):,} runs where the study has {runs:,}: "
        f"{sum(need) / runs:.1f} times the test maps' simulation.",
    ]
    return "\n".join(out)


def onepass(results: Path) -> str:
    rows = _csv(results / "evaluation/models.csv")
    # The sweep points (p<i>): not the learning curve, the ensemble or its members.
    full = [r for r in rows if re.fullmatch(r"p\d+", r["model_name"])]
    one = [r for r in full if r["model"] == "onepass"]
    if not one:
        return "This study's sweep has no one-pass network."
    o, others = one[0], [r for r in full if r["model"] not in ("onepass", "hog_rf", "cnn")]
    sel = next(r for r in full if r["selected"] == "True")

    def span(key: str, digits: int = 3, sep: str = "") -> str:
        v = sorted(float(r[key]) for r in others if r.get(key) not in (None, ""))
        return f"{v[0]:{sep}.{digits}f}-{v[-1]:{sep}.{digits}f}" if v else "-"

    real = [k for k in o if k.startswith("auc_real_")]
    dem = "".join(f", {float(o[k]):.3f} on the real DEM `{k[4:]}` against {span(k)}" for k in real)
    return (
        f"On this study (`evaluation/models.csv`, {o['test_maps_in_mean']} test maps in the "
        f"mean): the one-pass network{' is the selected model and' if o is sel else ''} "
        f"scores a validation AUC of {float(o['val_auc']):.3f} against {span('val_auc')} for "
        f"the MicroResNet points, a mean test AUC of {float(o['test_auc_mean']):.3f} "
        f"[{float(o['test_auc_mean_lo']):.3f}, {float(o['test_auc_mean_hi']):.3f}] against "
        f"{span('test_auc_mean')}{dem}, with {int(float(o['parameters'])):,} "
        f"parameters against {span('parameters', 0, ',')}. Test ECE "
        f"{float(o['test_ece_mean']):.3f} against {span('test_ece_mean')}."
    )


BY_MAPS = "validation_by_maps"  # configs/validation_by_maps.yaml's results folder


def validation(results: Path) -> str:
    """The study's selected model beside the by-maps overlay's, when that was run."""
    out = [
        "| validation | train samples | selected (validation AUC) | mean test AUC [95%] "
        "| test ECE | results |",
        "|---|---|---|---|---|---|",
    ]
    for folder in (results, results / BY_MAPS):
        if not (folder / "evaluation/models.csv").exists():
            out.append(
                f"| (not run) | | | | | `{folder.relative_to(results.parent)}/`: run "
                "`configs/validation_by_maps.yaml` to fill this row |"
            )
            continue
        card = _json(folder, "dataset/card.json")
        sel = next(r for r in _csv(folder / "evaluation/models.csv") if r["selected"] == "True")
        held = card["roles"]["validation"]
        mode = (
            f"held-out runs ({card['validation_fraction']:.0%})"
            if card["validation_by"] == "runs"
            else f"held-out maps ({', '.join(held)})"
        )
        out.append(
            f"| {mode} | {card['splits']['train']['samples']:,} | {sel['model']} "
            f"{sel['model_name']} "
            f"({float(sel['val_auc']):.3f}) | {float(sel['test_auc_mean']):.3f} "
            f"[{float(sel['test_auc_mean_lo']):.3f}, {float(sel['test_auc_mean_hi']):.3f}], "
            f"{sel['test_maps_in_mean']} maps | {float(sel['test_ece_mean']):.3f} "
            f"| `{folder.relative_to(results.parent)}/` |"
        )
    return "\n".join(out)


TABLES = {
    "footprint": footprint,
    "steady": steady,
    "heading": heading_spread,
    "spawns": spawns,
    "test_sets": test_sets,
    "onepass": onepass,
    "validation": validation,
}


def probe(results: Path) -> str:
    """The network against the simulator on the probe cells (probe/agreement.json and
    probe/disagreements.csv)."""
    a = _json(results, "probe/agreement.json")
    misses: dict[tuple[str, str, str], list[float]] = {}
    for r in _csv(results / "probe/disagreements.csv"):
        says = "traversable" if float(r["p_network"]) >= 0.5 else "not traversable"
        key = (r["obstacle"], r["unit"], says)
        misses.setdefault(key, []).append(float(r["magnitude"]))
    parts = []
    for (obstacle, unit, says), mags in sorted(misses.items()):
        scale, u = (100, "cm") if unit == "m" else (1, unit)
        values = ", ".join(f"{m * scale:g}" for m in sorted(set(mags)))
        cells = f"{len(mags)} cell{'s' * (len(mags) > 1)}"
        parts.append(f"{obstacle} {values} {u} ({cells}): the network says {says}")
    tail = f"; where they disagree: {'; '.join(parts)}" if parts else ""
    return (
        f"They agree on **{a['agree']} of the {a['cells']} cells** ({a['share']:.0%}, "
        f"`probe/agreement.json`){tail}."
    )


TABLES["probe"] = probe


def _stages(results: Path) -> dict[str, dict]:
    from stage_cost import stage_table

    return {r["rule"]: r for r in stage_table(results)}


# Imports timed per command for the start-up floor (best of this many; readme_tables.py's
# --startup-repeats sets it: 1 where only the table's form is checked).
STARTUP_REPEATS = 3


def _startup(results: Path, study_cpu: float | None, recorded: list | None = None) -> str:
    """The start-up floor: the one benchmarks/fresh_clone.sh measured right after the study
    (`recorded`), else measured now (the machine's speed then may not be the study's)."""
    from stage_cost import stage_table, startup_table

    rows = stage_table(results)
    st = recorded if recorded is not None else startup_table(rows, STARTUP_REPEATS)
    when = (
        "measured right after the study, in its clone"
        if recorded is not None
        else "measured when this table was written, not in the study's hour (this machine's "
        "speed drifts by up to 1.7x: the ratio to the study's CPU is only indicative)"
    )
    total, cpu = sum(r["cpu_s"] for r in st), sum(r["cpu_s"] for r in rows)
    top = ", ".join(
        f"{r['rule']} {r['cpu_s']:.0f}" for r in sorted(st, key=lambda r: -r["cpu_s"])[:5]
    )
    whole = f"{total / study_cpu:.0%} of the study's {study_cpu:,.0f}, " if study_cpu else ""
    return (
        f"a floor of {total:.0f} CPU-s: {whole}{total / cpu:.0%} of the jobs' {cpu:,.0f} "
        f"(target 10%), {when}: {top} CPU-s; imports made inside the stages' functions "
        "come on top"
    )


def _min_s(seconds: float) -> str:
    return f"{int(seconds // 60)} min {round(seconds % 60)} s"


def _oracle_cost(results: Path, jobs: int, cpu: float, wall: float) -> str:
    table = results / "oracle/summary.csv"
    if not jobs or not table.exists():
        return "no oracle stage in this study"
    rows = [r for r in _csv(table) if r["map"] != "all"]
    walks = sum(int(r["poses"]) * (int(r["repeats"]) + 1) for r in rows)
    return (
        f"{jobs} jobs (one per test map), {walks:,} walked windows (each pose's "
        f"repeats and its unjittered branch) after replaying the campaign jobs: {cpu:.0f} "
        f"CPU-s, {wall:.0f} s of job wall time"
    )


def cost(results: Path) -> str:
    """What the study cost: its fresh-clone wall time (results/benchmarks/fresh_clone.json,
    written by benchmarks/fresh_clone.sh) and the jobs' benchmark tables per stage."""
    st = _stages(results)
    cpu = sum(r["cpu_s"] for r in st.values())
    jobs = sum(r["jobs"] for r in st.values())

    def c(*rules: str) -> float:
        return sum(st[r]["cpu_s"] for r in rules if r in st)

    def w(*rules: str) -> float:
        return sum(st[r]["wall_s"] for r in rules if r in st)

    def n(*rules: str) -> int:
        return sum(st[r]["jobs"] for r in rules if r in st)

    fresh = results / "benchmarks/fresh_clone.json"
    if fresh.exists():
        f = json.loads(fresh.read_text())
        total = (
            f"**{_min_s(f['install_s'] + f['study_s'])}** on {f['date']} at commit "
            f"{f['commit']} ({f['cpus']} cores; load average before: {f['load_before']}): "
            f"{_min_s(f['install_s'])} install + {_min_s(f['study_s'])} study "
            f"(budget 30 min)"
        )
    else:
        f, total = {}, "not timed (run `benchmarks/fresh_clone.sh`)"
    study_cpu = f.get("study_cpu_s")
    ep = lf.episodes(results)
    probe_maps = set(ep.loc[ep["spawn"] == "cells", "map"])
    study_ep = ep[~ep["map"].isin(probe_maps)]
    sim_s = float(study_ep["end_s"].sum())
    sim_cpu = sum(
        float(next(csv.DictReader(t.read_text().splitlines(), delimiter="\t"))["cpu_time"])
        for t in (results / "benchmarks/simulate").glob("*/*.tsv")
        if t.parent.name not in probe_maps
    )
    card = _json(results, "dataset/card.json")
    rows = [
        ("full study from a fresh clone (the README command)", total),
        (
            "the jobs' CPU (`python benchmarks/stage_cost.py --results results`)",
            f"{cpu:,.0f} CPU-s in {jobs} jobs: simulation {c('simulate'):.0f}, navigation "
            f"walks {c('navigate'):.0f} + tuning walks {c('plan_tune_walks'):.0f}, training "
            f"{c('train'):.0f}, evaluation {c('evaluate'):.0f}, traversability maps "
            f"{c('travmap'):.0f}, the oracle {c('oracle'):.0f}, patches {c('patches'):.0f}",
        ),
        (
            "the study's whole CPU (Snakemake and every job, `benchmarks/fresh_clone.sh`)",
            f"{study_cpu:,.0f} CPU-s, {study_cpu / f['study_s'] / f['cpus']:.0%} of "
            f"{f['cpus']} cores over the study; beyond the jobs' benchmarks: "
            f"{study_cpu - cpu:,.0f}: "
            + (
                f"Snakemake's own process {f['snakemake_cpu_s']:,.0f} "
                f"({f['snakemake_cpu_s'] / study_cpu:.0%} of the study's; it samples each "
                "running job's processes every 0.5 s for the benchmarks), the rest "
                if f.get("snakemake_cpu_s") is not None
                else "Snakemake's own process, and "
            )
            + "the jobs' CPU that the benchmarks' sampling misses (a job shorter than its "
            "0.5 s interval reads 0)"
            if study_cpu
            else "not recorded (run `benchmarks/fresh_clone.sh`)",
        ),
        (
            "the jobs' start-up (per rule, a process importing what its command's handler "
            "imports, times its jobs: `stage_cost.py`)",
            _startup(results, study_cpu, f.get("startup")),
        ),
        (
            "campaign",
            f"{study_ep.groupby(['map', 'seed']).ngroups} jobs, {len(study_ep):,} runs on the "
            f"study maps: {sim_s:,.0f} simulated s in {sim_cpu:.0f} CPU-s, "
            f"{sim_s / max(sim_cpu, 1e-9):.1f}x real time per CPU second",
        ),
        (
            "training",
            f"{card['splits']['train']['samples']:,} training patches: {n('train')} models in "
            f"{c('train'):.0f} CPU-s, {w('train'):.0f} s of job wall time",
        ),
        (
            "evaluation",
            f"{n('evaluate')} jobs (every model on each test map): {c('evaluate'):.0f} CPU-s",
        ),
        (
            "the oracle (re-simulations of test poses)",
            _oracle_cost(results, n("oracle"), c("oracle"), w("oracle")),
        ),
        (
            "navigation benchmark",
            f"{n('navigate')} walking jobs in {w('navigate'):.0f} s of job wall time, "
            f"{n('plan_tune_walks')} tuning-walk jobs on training maps in "
            f"{w('plan_tune_walks'):.0f} s",
        ),
    ]
    if "small_s" in f:
        rows.append(
            (
                "small config (`tests/configs/small.yaml`, in the same clone after the study)",
                f"{_min_s(f['small_s'])} ({f['small_jobs']} jobs)",
            )
        )
    if "tests_s" in f:
        ok = "" if f["tests_rc"] == 0 else f", exit status {f['tests_rc']}"
        at = f.get("tests_commit", f["commit"])
        ok += f", commit {at}" if at != f["commit"] else ""
        rows.append(
            (
                "test suite (the README's test command, `.ci/run`, in another fresh clone "
                "after the study)",
                f"{_min_s(f['tests_s'])} with install and cluster start{ok}: "
                f"{f.get('tests_line', '')} (budget 15 min)",
            )
        )
    out = ["| what | figure |", "|---|---|"]
    out += [f"| {k} | {v} |" for k, v in rows]
    return "\n".join(out)


TABLES["cost"] = cost
