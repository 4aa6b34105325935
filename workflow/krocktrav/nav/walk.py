"""Walking a planned path in PyBullet: pure pursuit on Krock's heading control.

A trial drops the robot at the path's start, heading along it, lets it settle, then walks
with the existing gait; every pose step (1 / simulation.pose_rate_hz simulated seconds)
the heading target is set to the bearing of a look-ahead point `plan.lookahead_m` further
along the path than the point of the path nearest the robot (pure pursuit). The gait
turns on arcs of about 2 m radius at most (benchmarks/robot_turning.py), so the
look-ahead is of that order.

Outcome of a trial, first that applies (simulated time only):
- `reached`: the pose is within `plan.tolerance_m` of the goal;
- `flipped`: the body's up axis tilts more than `simulation.max_tilt_rad`;
- `left_map`: the pose comes within `simulation.edge_margin_m` of the map's edge;
- `stuck`: the pose moved less than `plan.stuck_m` over the last `plan.stuck_s`;
- `timeout`: `plan.time_limit_s` of walking passed;
- `gave_up` (closed loop): at a replan, every `plan.replan_s`, no plan from where the
  robot stands is predicted to succeed at least `plan.min_success`: it stops and says so.
A pair the planner found no path for is `no_path`, one whose plan it refused is
`refused`; neither is walked, except that open-loop methods walk a refused plan anyway
for the record (`walked_outcome`: what saying yes would have given; it calibrates the
predicted success and tells a false refusal). Every simulated
trial is one episode of the job's MCAP (the topics and records of the simulation
campaign, `sim.runlog`), so `krocktrav poses` reads it like any other run.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import atomic_path, read_json, write_json
from krocktrav.nav.lattice import arc_length
from krocktrav.nav.methods import TRIAL_KEYS
from krocktrav.sim.runlog import RunLog, code_version
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)

WALK_OUTCOMES = ("reached", "flipped", "left_map", "stuck", "timeout", "gave_up")
OUTCOMES = WALK_OUTCOMES + ("refused", "no_path")


class PurePursuit:
    """Look-ahead points on a polyline path (n, 2), progress kept monotone-ish: the
    nearest point is searched only a little behind and ahead of the last one, so a path
    that passes near itself does not make the robot skip a loop."""

    def __init__(self, path_xy: np.ndarray, lookahead_m: float, window_m: float = 1.5):
        p = np.asarray(path_xy, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise DataError(f"a path needs at least two (x, y) points, got shape {p.shape}")
        keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
        self.p = p[keep] if keep.sum() >= 2 else p[[0, -1]]
        seg = np.diff(self.p, axis=0)
        self.seg_len = np.linalg.norm(seg, axis=1)
        self.s = np.r_[0.0, np.cumsum(self.seg_len)]
        self.length_m = float(self.s[-1])
        self.lookahead_m = float(lookahead_m)
        self.window_m = float(window_m)
        self.progress_m = 0.0

    def point_at(self, s: float) -> np.ndarray:
        s = min(max(s, 0.0), self.length_m)
        i = int(min(np.searchsorted(self.s, s, side="right") - 1, len(self.seg_len) - 1))
        f = (s - self.s[i]) / self.seg_len[i] if self.seg_len[i] > 0 else 0.0
        return self.p[i] + f * (self.p[i + 1] - self.p[i])

    def target(self, x: float, y: float) -> tuple[float, float]:
        """The look-ahead point for a robot at (x, y); advances `progress_m`."""
        lo = np.searchsorted(self.s, self.progress_m - 0.5, side="right") - 1
        hi = np.searchsorted(self.s, self.progress_m + self.window_m, side="right")
        lo, hi = max(int(lo), 0), min(int(hi), len(self.seg_len))
        a, b = self.p[lo:hi], self.p[lo + 1 : hi + 1]
        d = b - a
        ln2 = np.maximum((d * d).sum(1), 1e-18)
        u = np.clip(((x - a[:, 0]) * d[:, 0] + (y - a[:, 1]) * d[:, 1]) / ln2, 0.0, 1.0)
        q = a + u[:, None] * d
        k = int(np.argmin((q[:, 0] - x) ** 2 + (q[:, 1] - y) ** 2))
        self.progress_m = float(self.s[lo + k] + u[k] * self.seg_len[lo + k])
        t = self.point_at(self.progress_m + self.lookahead_m)
        return float(t[0]), float(t[1])


@dataclass
class Trial:
    pair: int
    method: str
    outcome: str
    goal_x: float
    goal_y: float
    distance_m: float = 0.0  # start to goal, straight (SPL's shortest path)
    path_length_m: float | None = None  # the planned path (None: no path)
    episode: int = -1  # episode in the job's MCAP (-1: not simulated)
    start_ns: int = 0
    # None where the pair was not simulated (no path).
    x: float | None = None  # spawn pose
    y: float | None = None
    yaw: float | None = None
    z: float | None = None
    time_s: float | None = None  # walking time to the outcome (settling excluded)
    walked_m: float | None = None  # length of the pose's track while walking
    final_distance_m: float | None = None  # pose to goal at the end
    max_deviation_m: float | None = None  # farthest the pose came from the path
    path_probability: float | None = None  # the plan's, read from its maps
    predicted_success: float | None = None  # the plan's (None: straight line, no path)
    walked_outcome: str | None = None  # the walk's outcome (also of a refused plan)
    variant: int = 0  # the cost variant planned with (nav.tune's sweep; 0 otherwise)
    # Closed loop: [{t_s, x, y, yaw, action, path, predicted_success,
    # current_predicted_success}], the path thinned (null unless switched to).
    replans: list | None = None


def _path_heading(path: np.ndarray) -> float:
    """Heading of the path's first 0.3 m (the spawn yaw)."""
    d = np.linalg.norm(path - path[0], axis=1)
    far = np.nonzero(d >= min(0.3, d.max()))[0]
    v = path[far[0] if len(far) else -1] - path[0]
    return math.atan2(v[1], v[0])


def _heading_of_track(track: np.ndarray, w: int, n_back: int, fallback: float) -> float:
    """The walking direction over the last n_back steps (the body sways +-10 deg within a
    stride, so its axis is a poor heading); the fallback if the robot barely moved."""
    a, b = track[max(0, w - n_back)], track[w]
    if math.dist(a, b) < 0.05:
        return fallback
    return math.atan2(b[1] - a[1], b[0] - a[0])


def walk(
    krock,
    runlog: RunLog | None,
    hm: Heightmap,
    path_xy: np.ndarray,
    goal_xy: tuple[float, float],
    cfg: dict,
    episode: int = 0,
    start_ns: int = 0,
    on_pose=None,
    replan=None,
) -> dict:
    """Drop Krock at the path's start and follow the path; log every pose to `runlog`
    (if given) on the job clock from `start_ns`. `on_pose(krock, t)` is called at every
    pose step (pictures). `replan(x, y, yaw, progress_m)` (closed loop) is called every
    `plan.replan_s` simulated seconds of walking, with the progress along the path being
    followed: it returns a new path (n, 2) to follow, KEEP to go on with the current
    one, or None to give up (no acceptable plan remains). Returns the trial's spawn
    pose, outcome fields and the replans made."""
    sim, plan = cfg["simulation"], cfg["plan"]
    path = np.asarray(path_xy, dtype=np.float64)
    pursuit = PurePursuit(path, plan["lookahead_m"])
    x0, y0 = float(path[0, 0]), float(path[0, 1])
    yaw0 = _path_heading(path)
    z0 = float(hm.height_at(x0, y0)) + krock.standing_height_m + sim["drop_height_m"]
    krock.reset(x0, y0, yaw0, z0)
    rate = sim["pose_rate_hz"]
    dt = 1.0 / rate
    ns_per_step = int(round(1e9 * dt))
    n_settle = int(round(sim["settle_s"] * rate))
    n_walk = int(round(plan["time_limit_s"] * rate))
    n_stuck = max(1, int(round(plan["stuck_s"] * rate)))
    n_replan = max(1, int(round(plan["replan_s"] * rate))) if replan is not None else 0
    xmin, xmax, ymin, ymax = hm.bounds
    margin, max_tilt, tol = sim["edge_margin_m"], sim["max_tilt_rad"], plan["tolerance_m"]
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    track = np.empty((n_walk + 1, 2))
    outcome, k_end, dev = "timeout", n_walk, 0.0
    replans: list[dict] = []
    for k in range(n_settle + n_walk + 1):
        if k > 0:
            (krock.hold if k <= n_settle else krock.step)(dt)
        t_ns = start_ns + k * ns_per_step
        if runlog is not None:
            pos, _, tilt = runlog.state(krock, episode, k * dt, t_ns)
        else:
            pos, _, tilt = krock.pose_floats()
        if on_pose is not None:
            on_pose(krock, k * dt)
        if k < n_settle:
            continue
        w = k - n_settle  # walking steps so far
        track[w] = pos[0], pos[1]
        if math.hypot(pos[0] - gx, pos[1] - gy) <= tol:
            outcome = "reached"
        elif tilt > max_tilt:
            outcome = "flipped"
        elif min(pos[0] - xmin, xmax - pos[0], pos[1] - ymin, ymax - pos[1]) < margin:
            outcome = "left_map"
        elif w >= n_stuck and math.dist(track[w], track[w - n_stuck]) < plan["stuck_m"]:
            outcome = "stuck"
        else:
            if n_replan and w > 0 and w % n_replan == 0:
                near = pursuit.point_at(pursuit.progress_m)
                ahead = pursuit.point_at(pursuit.progress_m + 0.3)
                fallback = math.atan2(ahead[1] - near[1], ahead[0] - near[0])
                yaw = _heading_of_track(track, w, int(round(rate)), fallback)
                new = replan(float(pos[0]), float(pos[1]), yaw, pursuit.progress_m)
                replans.append({"t_s": round(w * dt, 3), "x": pos[0], "y": pos[1], "yaw": yaw})
                if new is None:
                    outcome = "gave_up"
                    k_end = w
                    break
                if new is not KEEP:
                    pursuit = PurePursuit(new, plan["lookahead_m"])
            tx, ty = pursuit.target(pos[0], pos[1])
            near = pursuit.point_at(pursuit.progress_m)
            dev = max(dev, math.hypot(pos[0] - near[0], pos[1] - near[1]))
            krock.set_heading(math.atan2(ty - pos[1], tx - pos[0]))
            continue
        k_end = w
        break
    tr = track[: k_end + 1]
    return {
        "x": x0,
        "y": y0,
        "yaw": yaw0,
        "z": z0,
        "outcome": outcome,
        "time_s": k_end * dt,
        "walked_m": float(np.linalg.norm(np.diff(tr, axis=0), axis=1).sum()),
        "final_distance_m": float(math.hypot(tr[-1, 0] - gx, tr[-1, 1] - gy)),
        "max_deviation_m": float(dev),
        "steps": n_settle + k_end + 1,
        "replans": replans,
    }


def load_plans(path: str) -> dict:
    plans = read_json(path)
    for key in ("map", "method", "pairs"):
        if key not in plans:
            raise DataError(f"{path}: plan file has no '{key}' (expected krocktrav plan output)")
    return plans


def _thin(path: np.ndarray, every_m: float = 0.25) -> list:
    """A path for the record: a point every `every_m` (and the last), 3 decimals."""
    s = arc_length(path)
    keep = np.unique(np.r_[np.searchsorted(s, np.arange(0.0, s[-1], every_m)), len(s) - 1])
    return np.round(path[keep], 3).tolist()


KEEP = object()  # replan's answer: go on with the path being followed


def replanner(planner, plan: dict, paths: list):
    """The `replan` callback of `walk` for a closed-loop method: plan again from the
    robot's pose with `planner` (the search bounded by what the rest of the current plan
    costs) and compare with the rest of the plan being followed, read on the same maps
    from the robot's pose: switch to the new plan if it is acceptable and predicted to
    succeed at least `plan.switch_margin` more often (a new path costs a turn the gait
    makes on 2 m arcs: ties keep the current one), else keep the current one if it is
    acceptable, else give up (None): neither reaches `planner.min_success`. Appends
    each decision (`action`, the new path thinned,
    both predictions) to `paths`. `plan` is the plan record walked first."""
    goal = tuple(plan["goal"][:2])
    state = {"waypoints": np.asarray(plan["waypoints"], float), "cost": plan.get("cost")}
    lookahead_m, switch_margin = planner.cfg["lookahead_m"], planner.cfg["switch_margin"]

    def replan(x: float, y: float, yaw: float, progress_m: float):
        cur = state["waypoints"]
        s = arc_length(cur)
        # The rest of the current plan as the robot would walk it from here: pure pursuit
        # heads for the point a look-ahead further on, so that leg is read on the maps
        # too (a robot that drifted onto bad ground shows it there).
        rest, rest_len = _rest_of(cur, s, progress_m + lookahead_m)
        left = rest_len / max(s[-1], 1e-9)
        bound = None if state["cost"] is None else state["cost"] * max(left, 0.2)
        res = planner.replan((x, y, yaw), goal, bound)
        new_p = res.predicted_success if res.waypoints else None
        if len(rest) >= 1 and rest_len > 1e-6:
            to = rest[0, :2]
            leg = [[x, y, math.atan2(to[1] - y, to[0] - x)]]
            keep_p = planner.predict(np.vstack([leg, rest]))
        else:  # at the end of the plan: pursuit goes on to the goal (a new plan from so
            keep_p = 1.0  # near may not exist: the turning radius)
        rec = {"predicted_success": new_p, "current_predicted_success": keep_p, "path": None}
        better = new_p is not None and new_p >= max(keep_p + switch_margin, planner.min_success)
        if res.status == "path" and better:
            state["waypoints"], state["cost"] = np.asarray(res.waypoints, float), res.cost
            rec["action"], rec["path"] = "switch", _thin(state["waypoints"][:, :2])
            paths.append(rec)
            return state["waypoints"][:, :2]
        if keep_p >= planner.min_success:
            rec["action"] = "keep"
            paths.append(rec)
            return KEEP
        rec["action"] = "give up"
        paths.append(rec)
        return None

    return replan


def _rest_of(w: np.ndarray, s: np.ndarray, progress_m: float) -> tuple[np.ndarray, float]:
    """The waypoints (x, y, yaw) of a path (arc length `s`) from `progress_m` along it on,
    and its length."""
    progress_m = min(max(progress_m, 0.0), float(s[-1]))
    i = int(min(np.searchsorted(s, progress_m, side="right") - 1, len(w) - 2))
    f = (progress_m - s[i]) / max(s[i + 1] - s[i], 1e-12)
    here = [*(w[i, :2] + f * (w[i + 1, :2] - w[i, :2])), w[i, 2]]
    return np.vstack([here, w[s > progress_m]]), float(s[-1] - progress_m)


class Simulator:
    """One PyBullet world with the map's terrain and Krock, for a job's walks."""

    def __init__(self, cfg: dict, hm: Heightmap):
        from krocktrav.sim.session import open_session

        self.hm, self.cfg = hm, cfg
        session = open_session(hm, cfg["robot"])
        self.client, self.krock, self.physics = session.client, session.krock, session.physics
        self.robot_meta = session.robot_meta()

    def close(self) -> None:
        self.client.disconnect()


def walk_pairs(
    cfg: dict,
    sim: Simulator,
    runlog: RunLog,
    planned: list[dict],
    method: str,
    planner=None,
    closed: bool = False,
    walk_refused: bool = False,
    variant: int = 0,
    first_episode: int = 0,
) -> list[Trial]:
    """Walk the planned pairs (plan records of nav.planner.plan_all) in `sim`, logging to
    `runlog`. `closed`: replan with `planner` every plan.replan_s from the robot's pose;
    `walk_refused`: walk refused plans too (their outcome stays `refused`)."""
    scfg = cfg["simulation"]
    ns_per_step = int(round(1e9 / scfg["pose_rate_hz"]))
    # Trials sit end to end on the job clock, one step apart, like simulation episodes.
    steps_per_trial = int(
        round((scfg["settle_s"] + cfg["plan"]["time_limit_s"]) * scfg["pose_rate_hz"])
    )
    trials, episode = [], first_episode
    for pr in planned:
        goal = pr["goal"][:2]
        tr = Trial(pr["pair"], method, "no_path", goal[0], goal[1], variant=variant)
        tr.distance_m = math.dist(pr["start"][:2], goal)
        tr.predicted_success = pr.get("predicted_success")
        tr.path_probability = pr.get("path_probability")
        has_path = bool(pr.get("waypoints")) and pr.get("length_m") is not None
        if pr["status"] == "path" or (walk_refused and pr.get("refused") and has_path):
            tr.path_length_m = float(pr["length_m"])
            tr.episode, tr.start_ns = episode, episode * (steps_per_trial + 1) * ns_per_step
            replan, paths = None, []
            if closed and planner is not None and planner.lattice is not None:
                replan = replanner(planner, pr, paths)

            res = walk(
                sim.krock,
                runlog,
                sim.hm,
                np.array(pr["waypoints"])[:, :2],
                goal,
                cfg,
                tr.episode,
                tr.start_ns,
                replan=replan,
            )
            res.pop("steps")
            rp = res.pop("replans")
            for k, v in res.items():
                setattr(tr, k, v)
            tr.walked_outcome = tr.outcome
            if pr["status"] != "path":
                tr.outcome = "refused"
            if closed:
                tr.replans = [{**r, **p} for r, p in zip(rp, paths, strict=True)]
            episode += 1
        elif pr.get("refused"):
            tr.outcome = "refused"
        trials.append(tr)
        log.info(
            "%s pair %d: %s (walked: %s) in %s s (path %s m, predicted %s)",
            method,
            tr.pair,
            tr.outcome,
            tr.walked_outcome,
            tr.time_s,
            tr.path_length_m,
            tr.predicted_success,
        )
    return trials


def write_runlog_meta(cfg: dict, runlog: RunLog, sim: Simulator, job: dict, trials: list) -> None:
    """The MCAP's records: the job, the robot, physics, episodes and trials."""
    scfg = cfg["simulation"]
    runlog.meta(
        "job",
        {
            **job,
            "heightmap": sim.hm.describe(),
            "code_version": code_version(),
            "pose_rate_hz": scfg["pose_rate_hz"],
            "settle_s": scfg["settle_s"],
            "drop_height_m": scfg["drop_height_m"],
            "plan": {k: cfg["plan"][k] for k in TRIAL_KEYS},
        },
    )
    runlog.meta("robot", sim.robot_meta)
    runlog.meta("physics", sim.physics)
    runlog.meta(
        "episodes",
        [
            {
                "episode": t.episode,
                "start_ns": t.start_ns,
                "x": t.x,
                "y": t.y,
                "yaw": t.yaw,
                "z": t.z,
                "end_s": (t.time_s or 0.0) + scfg["settle_s"],
                "end_reason": t.walked_outcome,
            }
            for t in trials
            if t.episode >= 0
        ],
    )
    runlog.meta("trials", [asdict(t) for t in trials])


def run_trials(cfg: dict, heightmap_path: str, plans_path: str, out_mcap: str, out_json: str):
    """Walk every planned path of one plan file open loop (`krocktrav plan-trials`): one
    terrain build; the trials' MCAP and their outcomes (docs/formats.md), atomically."""
    plans = load_plans(plans_path)
    sim = Simulator(cfg, Heightmap.load(heightmap_path))
    with atomic_path(out_mcap) as tmp:
        runlog = RunLog(tmp)
        trials = walk_pairs(cfg, sim, runlog, plans["pairs"], plans["method"])
        job = {"map": plans["map"], "method": plans["method"], "seed": int(plans.get("seed") or 0)}
        write_runlog_meta(cfg, runlog, sim, job, trials)
        runlog.close()
    sim.close()
    write_json(
        out_json,
        {"map": plans["map"], "method": plans["method"], "trials": [asdict(t) for t in trials]},
    )
    return trials
