"""The planning benchmark in one process, and its table.

Runs what the plan rules run (rules/plan.smk: pairs, terrain / truth maps, plans, trials,
summary), with the same library calls, on heightmaps you name, and prints the benchmark
table (success with Wilson 95 % intervals; walking time and walked length of the reached
trials with bootstrap 95 % intervals; outcomes) plus the planner's cost per query.

    # a study's own result (after `snakemake plan_all`):
    python benchmarks/plan_trials.py --summary results/plan/summary.json
    # quick, in-process, on terrain files (heights .npy + .json sidecar):
    python benchmarks/plan_trials.py --heightmaps results/terrain/eval_walls_01.npy \\
        --pairs 5 --methods straight terrain [--network eval_walls_01=results/travmap/eval_walls_01]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from krocktrav import config
from krocktrav.io import read_json


def _fmt(v, lo, hi, digits=2) -> str:
    if v is None:
        return "-"
    if lo is None:
        return f"{v:.{digits}f}"
    return f"{v:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def table(summary: dict) -> str:
    head = (
        "| method | map | trials | reached | success [95% CI] | time s [95% CI] "
        "| walked m [95% CI] | stuck | flipped | left map | timeout | no path |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in summary["rows"]:
        lines.append(
            f"| {r['method']} | {r['map']} | {r['trials']} | {r['reached']} "
            f"| {_fmt(r['success'], r['success_lo'], r['success_hi'])} "
            f"| {_fmt(r['time_s'], r['time_lo'], r['time_hi'], 1)} "
            f"| {_fmt(r['walked_m'], r['walked_lo'], r['walked_hi'])} "
            f"| {r['stuck']} | {r['flipped']} | {r['left_map']} | {r['timeout']} | {r['no_path']} |"
        )
    gaps = [
        f"- success {name.replace('-', ' minus ')}: "
        f"{_fmt(g['gap'], g['gap_lo'], g['gap_hi'])} over {g['pairs']} pairs"
        for name, g in summary["paired_success_gap"].items()
        if g is not None
    ]
    return "\n".join(lines + [""] + gaps)


def run(args) -> dict:
    from krocktrav.sim.walk import run_trials
    from krocktrav.use import plan, plan_bench, truth_maps
    from krocktrav.use.terrain_cost import terrain_maps
    from krocktrav.world.heightmap import Heightmap

    raw = {"maps": {"train": ["x"], "test": ["y"]}, "plan": {"pairs_per_map": args.pairs}}
    if args.config:
        import yaml

        raw = yaml.safe_load(Path(args.config).read_text())
        raw.setdefault("plan", {})["pairs_per_map"] = args.pairs
    cfg = config.validate(raw, "benchmark")
    pc = cfg["plan"]
    network = dict(n.split("=", 1) for n in args.network)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trial_files, costs = [], []
    for hpath in args.heightmaps:
        name = Path(hpath).stem
        hm = Heightmap.load(hpath)
        pairs = plan_bench.make_pairs(hm, name, pc)
        print(f"{name}: {hm.size_m} m, {pairs['found']} pairs", flush=True)
        for method in args.methods:
            maps = None
            if method == "terrain":
                maps = terrain_maps(hm, pc["terrain"], pc["stride_px"], pc["headings"])
            elif method == "truth":
                t0 = time.process_time()
                thr = args.truth_threshold
                maps = truth_maps.to_grid(
                    truth_maps.measure(cfg, hm, thr), hm, pc["stride_px"], pc["headings"]
                )
                print(f"  truth maps: {time.process_time() - t0:.0f} CPU s", flush=True)
            elif method == "network":
                if name not in network:
                    print(f"  network: no maps given for {name} (--network {name}=DIR)")
                    continue
                d = Path(network[name])
                maps = plan.load_oriented_maps(d / "headings.npy", d / "travmap.json")
            t0 = time.process_time()
            planned = plan.plan_all(pc, method, pairs["pairs"], maps)
            t_plan = time.process_time() - t0
            if maps is not None:
                costs.append((name, method, maps.probs.shape, t_plan, len(planned)))
            pfile = out / f"{name}.{method}.plans.json"
            pfile.write_text(
                json.dumps({"map": name, "method": method, "seed": pc["seed"], "pairs": planned})
            )
            t0 = time.process_time()
            tfile = out / f"{name}.{method}.trials.json"
            trials = run_trials(
                cfg, hpath, str(pfile), str(out / f"{name}.{method}.mcap"), str(tfile)
            )
            print(
                f"  {method}: plan {t_plan:.1f} CPU s, trials {time.process_time() - t0:.1f} CPU s:"
                f" {[t.outcome for t in trials]}",
                flush=True,
            )
            trial_files.append(str(tfile))
    summary = plan_bench.summarise(trial_files, str(out / "summary.json"), str(out / "summary.csv"))
    print("\nplanner cost (lattice build + one Dijkstra per pair, CPU):")
    for name, method, shape, t, n in costs:
        k, ny, nx = shape
        states = f"{k} x {ny} x {nx} = {k * ny * nx:,} states"
        print(f"  {name} {method}: {states}, {t:.2f} s for {n} pairs")
    return summary


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--summary", help="print the table of a summary.json and stop")
    p.add_argument("--heightmaps", nargs="*", default=[], help="terrain .npy files")
    p.add_argument("--config", help="a study config (its plan section); else the defaults")
    p.add_argument("--pairs", type=int, default=3)
    p.add_argument("--methods", nargs="+", default=["straight", "terrain"])
    p.add_argument("--network", nargs="*", default=[], help="MAP=DIR of travmap files")
    p.add_argument("--truth-threshold", type=float, default=0.19, help="label threshold (m)")
    p.add_argument("--out", default="/tmp/krocktrav-plan-bench")
    a = p.parse_args()
    summary = read_json(a.summary) if a.summary else run(a)
    print()
    print(table(summary))


if __name__ == "__main__":
    main()
