"""Plans that say yes or no: a lattice (nav.lattice), a success model and a threshold;
and the planning job (`krocktrav plan`) and its record.

Every plan reports its predicted success: the path's success probability read from the
maps, prod p^(ds x windows_per_m), recalibrated on the training maps' walks
(`SuccessModel`, nav.tune). A plan predicted to succeed less often than
`min_success` is refused: the answer is "no path", with the reason and the refused path
kept for the record.

The maps come through `krocktrav.use.oriented_maps`, the one reader of their files.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass, replace

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import read_json, write_json
from krocktrav.nav.lattice import (
    SAMPLE_CELLS,
    PlanResult,
    build_lattice,
    path_probability,
    plan_path,
    resample,
    straight_line,
)
from krocktrav.nav.methods import maps_kind
from krocktrav.use import oriented_maps
from krocktrav.use.oriented_maps import OrientedMaps
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SuccessModel:
    """Predicted success of a plan from the maps' path probability q: sigmoid(a + b
    logit q) (Platt scaling, fitted on the training maps' walks by nav.tune); a = 0,
    b = 1 is q itself."""

    a: float = 0.0
    b: float = 1.0

    def __call__(self, q):
        q = np.clip(np.asarray(q, dtype=np.float64), 1e-9, 1 - 1e-9)
        z = self.a + self.b * np.log(q / (1 - q))
        return 1.0 / (1.0 + np.exp(-z))


class Planner:
    """One lattice, its success model and threshold: plans that say yes or no.

    `plan` answers a query from a start pose; `replan` from where the robot walks (its
    heading fixed: the gait cannot turn on the spot), searching no further than a
    multiple of the last plan's remaining cost before it widens to the whole map."""

    def __init__(
        self,
        maps: OrientedMaps | None,
        plan_cfg: dict,
        success: SuccessModel | None = None,
        min_success: float = 0.0,
    ):
        self.cfg = plan_cfg
        self.lattice = build_lattice(maps, plan_cfg) if maps is not None else None
        self.success = success or SuccessModel()
        self.min_success = float(min_success)

    def _judge(self, res: PlanResult) -> PlanResult:
        if res.status != "path" or res.path_probability is None:
            return res
        res.predicted_success = float(self.success(res.path_probability))
        if res.predicted_success < self.min_success:
            res.status, res.refused = "no path", True
            res.reason = (
                f"predicted success {res.predicted_success:.3f} is below plan.min_success "
                f"{self.min_success:.3f}"
            )
        return res

    def predict(self, waypoints) -> float:
        """The predicted success of walking these waypoints ([x, y, yaw] rows, dense as
        a plan's): the maps read at each one's cell and heading, as `plan_path` reads a
        path's samples."""
        maps, cfg = self.lattice.maps, self.cfg
        w = resample(np.asarray(waypoints, float), SAMPLE_CELLS * maps.spacing_m)
        i, j = maps.cell(w[:, 0], w[:, 1])
        _, ny, nx = maps.probs.shape
        if not ((i >= 0) & (i < ny) & (j >= 0) & (j < nx)).all():
            return 0.0
        p = maps.probs[maps.heading_index(w[:, 2]), i, j].astype(np.float64)
        if not np.isfinite(p).all():
            return 0.0  # unknown ground ahead: no plan goes there
        ds = np.r_[np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1), 0.0]
        return float(self.success(path_probability(p, ds, cfg["cost"])))

    def plan(self, start, goal) -> PlanResult:
        if self.lattice is None:
            return straight_line(tuple(start), tuple(goal))
        return self._judge(plan_path(self.lattice, tuple(start), tuple(goal), self.cfg))

    def replan(self, pose, goal, last_cost: float | None = None) -> PlanResult:
        args = (self.lattice, tuple(pose), tuple(goal), self.cfg, "fixed")
        res = PlanResult("no path")
        if last_cost is not None and np.isfinite(last_cost):
            res = plan_path(*args, limit=2.0 * last_cost + 5.0)
        if res.status != "path":
            res = plan_path(*args)
        return self._judge(res)


# ------------------------------------------------------------------------ plan files


def plan_all(planner: Planner, method: str, queries: list[dict]) -> list[dict]:
    """Plan every query ({"pair", "start": [x, y, yaw], "goal": [x, y]})."""
    out = []
    for q in queries:
        start, goal = tuple(q["start"]), tuple(q["goal"][:2])
        res = planner.plan(start, goal)
        out.append({"pair": q["pair"], "start": list(start), "goal": list(goal), **asdict(res)})
        log.info("%s pair %s: %s %s", method, q["pair"], res.status, res.reason or "")
    return out


def read_pairs(path: str) -> dict:
    """A pairs file (nav.bench.write_pairs), checked."""
    pairs_file = read_json(path)
    if "pairs" not in pairs_file:
        raise DataError(f"{path}: not a pairs file (no 'pairs')")
    return pairs_file


def method_maps(command: str, method: str, npy: str | None, sidecar: str | None):
    """A method's map kind and its oriented maps (None for the straight line)."""
    kind = maps_kind(method)
    if kind is None:
        return None, None
    if npy is None or sidecar is None:
        raise DataError(f"{command}: method '{method}' needs --maps and --maps-info")
    return kind, oriented_maps.load(npy, sidecar)


def inside_walk(maps: OrientedMaps | None, hm: Heightmap, margin_m: float):
    """The maps with every grid point closer than `margin_m` to the heightmap's edge
    unknown. A walk ends there (`left_map`, simulation.edge_margin_m), so no method may
    plan there: the terrain cost is known to half its footprint from the edge, the
    network's maps only where the patch fits, and without this the terrain cost's plans
    ran along the edge and off the map."""
    if maps is None:
        return None
    near = hm.distance_to_edge(*np.meshgrid(maps.xs, maps.ys)) < margin_m
    return replace(maps, probs=np.where(near[None], np.nan, maps.probs)) if near.any() else maps


def planner_for(cfg: dict, kind: str | None, maps: OrientedMaps | None, tuning: dict | None):
    """The planner of a map kind (None: the straight line): the plan config with the
    tuned cost, success model and threshold (plan/tuning/<kind>.json) where the config
    leaves them to the data."""
    pc = dict(cfg["plan"])
    t = (tuning or {}).get("methods", {}).get(kind)
    success, min_success = SuccessModel(), 0.0
    if t is not None:
        pc["cost"] = {**pc["cost"], **t["cost"]}
        success = SuccessModel(**t["calibration"])
        min_success = t["min_success"]
    if isinstance(pc.get("min_success"), int | float):  # a fixed threshold wins
        min_success = float(pc["min_success"])
    return Planner(maps, pc, success, min_success)


def run(
    cfg: dict,
    map_name: str,
    method: str,
    out: str,
    pairs_path: str | None = None,
    maps_npy: str | None = None,
    maps_sidecar: str | None = None,
    start: list[float] | None = None,
    goal: list[float] | None = None,
    tuning_path: str | None = None,
) -> dict:
    """The `krocktrav plan` command: plan the pairs of a pairs file, or one start/goal
    given on the command line; write the plan file (docs/formats.md)."""
    import time

    seed = None
    if pairs_path is not None:
        pairs_file = read_pairs(pairs_path)
        queries, seed = pairs_file["pairs"], pairs_file.get("seed")
    elif start is not None and goal is not None:
        queries = [{"pair": 0, "start": list(start), "goal": list(goal)}]
    else:
        raise DataError("plan: give --pairs, or --start X Y YAW and --goal X Y")
    kind, maps = method_maps("plan", method, maps_npy, maps_sidecar)
    tuning = read_json(tuning_path) if tuning_path else None
    t0 = time.perf_counter()
    planner = planner_for(cfg, kind, maps, tuning)
    pairs = plan_all(planner, method, queries)
    result = plan_record(planner, map_name, method, seed, maps_npy, maps, pairs)
    # Time goes to the log, not the file: same config, same bytes.
    log.info(
        "%s %s: %d pairs planned in %.2f s", map_name, method, len(pairs), time.perf_counter() - t0
    )
    write_json(out, result)
    return result


def plan_record(planner: Planner, map_name, method, seed, maps_npy, maps, pairs) -> dict:
    """The plan file's content (docs/formats.md, plan/<map>/<method>/plans.json)."""
    pc = planner.cfg
    return {
        "map": map_name,
        "method": method,
        "seed": seed,
        "maps": None if maps is None else {"file": str(maps_npy), "shape": list(maps.probs.shape)},
        "lattice": {k: pc[k] for k in ("step_m", "turn_radius_m", "tolerance_m", "cost")},
        "success_model": asdict(planner.success),
        "min_success": planner.min_success,
        "found": sum(p["status"] == "path" for p in pairs),
        "refused": sum(bool(p["refused"]) for p in pairs),
        "pairs": pairs,
    }
