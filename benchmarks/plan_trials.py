"""The navigation benchmark in one process, and its table.

Runs what the plan rules run (rules/plan.smk: pairs, terrain / truth maps, plans and
walks, summary), with the same library calls, on heightmaps you name, and prints the
benchmark table: per method and map the pairs' classes, success on feasible pairs,
correct and false refusals, the score (success plus correct refusal), SPL, time to goal
and the ECE of the predicted success; then the paired differences.

    # a study's own result (after `snakemake plan_all`):
    python benchmarks/plan_trials.py --summary results/plan/summary.json
    # quick, in-process, on terrain files (heights .npy + .json sidecar), a fixed threshold:
    python benchmarks/plan_trials.py --heightmaps results/terrain/eval_walls_01.npy \\
        --pairs 5 --methods straight terrain --min-success 0.3 \\
        [--network eval_walls_01=results/travmap/eval_walls_01]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from krocktrav import config
from krocktrav.files import read_json, write_json


def _rate(v: dict, digits: int = 2) -> str:
    if v["rate"] is None:
        return "-"
    return f"{v['k']}/{v['n']} {v['rate']:.{digits}f} [{v['lo']:.{digits}f}, {v['hi']:.{digits}f}]"


def _num(v, digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def table(summary: dict) -> str:
    head = (
        "| method | map | feasible / infeasible / unknown | success on feasible "
        "| correct refusals | false refusals | score | SPL | time s | ECE | outcomes |"
    )
    lines = [head, "|" + "---|" * 11]
    outcomes = ("reached", "refused", "no_path", "gave_up", "stuck", "flipped", "left_map")
    for r in summary["rows"]:
        o = ", ".join(f"{r[k]} {k}" for k in outcomes if r.get(k))
        lines.append(
            f"| {r['method']} | {r['map']} | {r['feasible']} / {r['infeasible']} / "
            f"{r['unknown']} | {_rate(r['success_feasible'])} | {_rate(r['correct_refusal'])} "
            f"| {_rate(r['false_refusal'])} | {_rate(r['score'])} | {_num(r['spl'])} "
            f"| {_num(r['time_s'], 1)} | {_num(r['ece'], 3)} | {o} |"
        )
    gaps = [
        f"- score {name.replace('-', ' minus ')}: {g['gap']:+.3f} "
        f"[{_num(g['gap_lo'], 3)}, {_num(g['gap_hi'], 3)}] over {g['pairs']} pairs; "
        f"success on feasible {_num(g['success_gap'], 3)} over {g['feasible_pairs']}"
        for name, g in summary["paired"].items()
        if g is not None
    ]
    c = summary["classes"]
    head = f"{summary['pairs']} pairs: " + ", ".join(f"{n} {k}" for k, n in c.items())
    return "\n".join([head, ""] + lines + [""] + gaps)


def run(args) -> dict:
    from krocktrav.nav import bench, navigate, truth_maps
    from krocktrav.nav.methods import maps_kind
    from krocktrav.nav.terrain_cost import terrain_maps
    from krocktrav.use import oriented_maps
    from krocktrav.world.heightmap import Heightmap

    raw = {"maps": {"train": ["x"], "test": ["y"]}, "plan": {}}
    if args.config:
        import yaml

        raw = yaml.safe_load(Path(args.config).read_text())
    raw.setdefault("plan", {}).update(pairs_per_map=args.pairs, min_success=args.min_success)
    cfg = config.validate(raw, "benchmark")
    pc = cfg["plan"]
    network = dict(n.split("=", 1) for n in args.network)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trial_files = []
    for hpath in args.heightmaps:
        name = Path(hpath).stem
        hm = Heightmap.load(hpath)
        pairs = bench.make_pairs(hm, name, pc)
        write_json(out / f"{name}.pairs.json", pairs)
        print(f"{name}: {hm.size_m} m, {pairs['found']} pairs", flush=True)
        for method in args.methods:
            kind, maps_dir = maps_kind(method), None
            if kind == "terrain":
                maps_dir = out / f"{name}.terrain_maps"
                maps = terrain_maps(hm, pc["terrain"], pc["stride_px"], pc["headings"])
                oriented_maps.save(maps, maps_dir, map=name, method="terrain")
            elif kind == "truth":
                t0 = time.process_time()
                maps = truth_maps.to_grid(
                    truth_maps.measure(cfg, hm, args.truth_threshold),
                    hm,
                    pc["stride_px"],
                    pc["headings"],
                )
                maps_dir = out / f"{name}.truth_maps"
                oriented_maps.save(maps, maps_dir, map=name, method="truth")
                print(f"  truth maps: {time.process_time() - t0:.0f} CPU s", flush=True)
            elif kind == "network":
                if name not in network:
                    print(f"  {method}: no maps given for {name} (--network {name}=DIR)")
                    continue
                maps_dir = Path(network[name])
            t0 = time.process_time()
            tfile = out / f"{name}.{method}.trials.json"
            res = navigate.run(
                cfg,
                map_name=name,
                method=method,
                heightmap=hpath,
                pairs_path=str(out / f"{name}.pairs.json"),
                out_plans=str(out / f"{name}.{method}.plans.json"),
                out_mcap=str(out / f"{name}.{method}.mcap"),
                out_trials=str(tfile),
                maps_npy=None if maps_dir is None else str(maps_dir / "headings.npy"),
                maps_info=None if maps_dir is None else str(maps_dir / "travmap.json"),
            )
            print(
                f"  {method}: {time.process_time() - t0:.1f} CPU s: "
                f"{[t['outcome'] for t in res['trials']]}",
                flush=True,
            )
            trial_files.append(str(tfile))
    return bench.summarise(trial_files, str(out / "summary.json"), str(out / "summary.csv"))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--summary", help="print the table of a summary.json and stop")
    p.add_argument("--heightmaps", nargs="*", default=[], help="terrain .npy files")
    p.add_argument("--config", help="a study config (its plan section); else the defaults")
    p.add_argument("--pairs", type=int, default=3)
    p.add_argument("--methods", nargs="+", default=["straight", "terrain"])
    p.add_argument("--min-success", type=float, default=0.3, help="the refusal threshold")
    p.add_argument("--network", nargs="*", default=[], help="MAP=DIR of travmap files")
    p.add_argument("--truth-threshold", type=float, default=0.19, help="label threshold (m)")
    p.add_argument("--out", default="/tmp/krocktrav-plan-bench")
    a = p.parse_args()
    summary = read_json(a.summary) if a.summary else run(a)
    print()
    print(table(summary))


if __name__ == "__main__":
    main()
