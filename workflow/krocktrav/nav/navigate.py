"""One navigation job: plan every pair of a map with one method and walk the plans.

Methods (`plan.methods`): the maps they plan on, and whether they replan as they walk.
- `network`: the model's traversability maps, closed loop (replan every plan.replan_s);
- `network_open`: the same maps, the plan made once at the start (open loop), so that
  the gain of replanning is measured; refused plans are walked anyway, for the record;
- `terrain` / `terrain_open`: a slope and step cost from the heightmap (no learning);
- `truth`: maps measured in the simulator (the oracle's maps; costly), closed loop;
- `straight`: the straight line, no maps, never refuses.
Every method with maps refuses a plan predicted below its threshold (plan.min_success,
chosen on the training maps by nav.tune unless the config fixes it).

A tuning job (`tune=True`, on a training map) plans with each cost variant of
`plan.tune` and walks every plan open loop, refused or not: what nav.tune fits the
success model and chooses the threshold from.
"""

from __future__ import annotations

import logging
from dataclasses import asdict

from krocktrav.errors import DataError
from krocktrav.files import atomic_path, read_json, write_json
from krocktrav.nav import planner as planning
from krocktrav.nav.methods import METHODS, TUNED, tune_variants
from krocktrav.nav.walk import Simulator, walk_pairs, write_runlog_meta
from krocktrav.sim.runlog import RunLog
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)


def variants(cfg: dict, tune: bool, kind: str | None) -> list[dict]:
    """The cost settings planned with: the tuning sweep's, or the config's one."""
    return tune_variants(cfg["plan"], kind) if tune else [{}]


def run(
    cfg: dict,
    map_name: str,
    method: str,
    heightmap: str,
    pairs_path: str,
    out_plans: str,
    out_mcap: str,
    out_trials: str,
    maps_npy: str | None = None,
    maps_info: str | None = None,
    tuning_path: str | None = None,
    tune: bool = False,
) -> dict:
    """Plan and walk one (map, method); write plans.json, trials.mcap and trials.json."""
    kind, maps = planning.method_maps("navigate", method, maps_npy, maps_info)
    closed = METHODS[method][1] and not tune
    pairs_file = planning.read_pairs(pairs_path)
    tuning = read_json(tuning_path) if tuning_path and not tune else None
    if kind in TUNED and not tune and tuning is None and cfg["plan"]["min_success"] == "auto":
        raise DataError(
            f"navigate {map_name} {method}: plan.min_success is 'auto' and no tuning file "
            "was given (plan/tuning.json, made on the training maps)"
        )
    sim = Simulator(cfg, Heightmap.load(heightmap))
    maps = planning.inside_walk(maps, sim.hm, cfg["simulation"]["edge_margin_m"])
    plans, trials = [], []
    with atomic_path(out_mcap) as tmp:
        runlog = RunLog(tmp)
        for v, cost in enumerate(variants(cfg, tune, kind)):
            vcfg = {**cfg, "plan": {**cfg["plan"], "cost": {**cfg["plan"]["cost"], **cost}}}
            if tune:  # walk everything: the success model and threshold come from these
                planner = planning.planner_for(vcfg, kind, maps, None)
                planner.min_success = 0.0
            else:
                planner = planning.planner_for(vcfg, kind, maps, tuning)
            planned = planning.plan_all(planner, method, pairs_file["pairs"])
            rec = planning.plan_record(
                planner, map_name, method, pairs_file.get("seed"), maps_npy, maps, planned
            )
            plans.append({"variant": v, "cost_variant": cost, **rec})
            trials += walk_pairs(
                vcfg,
                sim,
                runlog,
                planned,
                method,
                planner,
                closed=closed,
                walk_refused=not closed,
                variant=v,
                first_episode=sum(t.episode >= 0 for t in trials),
            )
        job = {"map": map_name, "method": method, "seed": int(pairs_file.get("seed") or 0)}
        write_runlog_meta(cfg, runlog, sim, job, trials)
        runlog.close()
    sim.close()
    head = {"map": map_name, "method": method, "tune": tune, "closed_loop": closed}
    write_json(out_plans, {**head, **plans[0], "variants": plans} if tune else {**head, **plans[0]})
    out = {**head, "trials": [asdict(t) for t in trials]}
    write_json(out_trials, out)
    return out
