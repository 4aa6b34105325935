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
- `timeout`: `plan.time_limit_s` of walking passed.
A pair the planner found no path for is `no_path` and not simulated. Every simulated
trial is one episode of the job's MCAP (the topics and records of the simulation
campaign, `sim.runlog`), so `krocktrav poses` reads it like any other run.
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass

import numpy as np

from krocktrav.errors import DataError
from krocktrav.io import atomic_path, read_json, write_json
from krocktrav.sim.runlog import RunLog, code_version
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)

OUTCOMES = ("reached", "flipped", "left_map", "stuck", "timeout", "no_path")
TRIAL_KEYS = ("tolerance_m", "time_limit_s", "stuck_s", "stuck_m", "lookahead_m")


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


def _path_heading(path: np.ndarray) -> float:
    """Heading of the path's first 0.3 m (the spawn yaw)."""
    d = np.linalg.norm(path - path[0], axis=1)
    far = np.nonzero(d >= min(0.3, d.max()))[0]
    v = path[far[0] if len(far) else -1] - path[0]
    return math.atan2(v[1], v[0])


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
) -> dict:
    """Drop Krock at the path's start and follow the path; log every pose to `runlog`
    (if given) on the job clock from `start_ns`. `on_pose(krock, t)` is called at every
    pose step (pictures). Returns the trial's spawn pose and outcome fields."""
    sim, plan = cfg["simulation"], cfg["plan"]
    path = np.asarray(path_xy, dtype=np.float64)
    pursuit = PurePursuit(path, plan["lookahead_m"])
    x0, y0 = float(path[0, 0]), float(path[0, 1])
    yaw0 = _path_heading(path)
    z0 = float(hm.height_at(x0, y0)) + krock.standing_height_m + sim["drop_height_m"]
    krock.reset(x0, y0, yaw0, z0)
    dt = 1.0 / sim["pose_rate_hz"]
    ns_per_step = int(round(1e9 * dt))
    n_settle = int(round(sim["settle_s"] * sim["pose_rate_hz"]))
    n_walk = int(round(plan["time_limit_s"] * sim["pose_rate_hz"]))
    n_stuck = max(1, int(round(plan["stuck_s"] * sim["pose_rate_hz"])))
    xmin, xmax, ymin, ymax = hm.bounds
    margin, max_tilt, tol = sim["edge_margin_m"], sim["max_tilt_rad"], plan["tolerance_m"]
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    track = np.empty((n_walk + 1, 2))
    outcome, k_end, dev = "timeout", n_walk, 0.0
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
        tx, ty = pursuit.target(pos[0], pos[1])
        near = pursuit.point_at(pursuit.progress_m)
        dev = max(dev, math.hypot(pos[0] - near[0], pos[1] - near[1]))
        krock.set_heading(math.atan2(ty - pos[1], tx - pos[0]))
        if math.hypot(pos[0] - gx, pos[1] - gy) <= tol:
            outcome = "reached"
        elif tilt > max_tilt:
            outcome = "flipped"
        elif min(pos[0] - xmin, xmax - pos[0], pos[1] - ymin, ymax - pos[1]) < margin:
            outcome = "left_map"
        elif w >= n_stuck and math.dist(track[w], track[w - n_stuck]) < plan["stuck_m"]:
            outcome = "stuck"
        else:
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
    }


def load_plans(path: str) -> dict:
    plans = read_json(path)
    for key in ("map", "method", "pairs"):
        if key not in plans:
            raise DataError(f"{path}: plan file has no '{key}' (expected krocktrav plan output)")
    return plans


def run_trials(cfg: dict, heightmap_path: str, plans_path: str, out_mcap: str, out_json: str):
    """Walk every planned path of one (map, method) plan file in one process (one terrain
    build); write the trials' MCAP and their outcomes (docs/formats.md) atomically."""
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    from krocktrav.sim import robot
    from krocktrav.sim.simulate import malloc_for_big_allocations
    from krocktrav.world.heightfield import add_heightfield_tiles

    malloc_for_big_allocations()
    plans = load_plans(plans_path)
    rcfg, sim = cfg["robot"], cfg["simulation"]
    hm = Heightmap.load(heightmap_path)
    client = BulletClient(pybullet.DIRECT)
    physics = robot.configure_physics(client)
    add_heightfield_tiles(client, hm)
    krock = robot.Krock(client, rcfg["urdf"], rcfg["gait"])
    ns_per_step = int(round(1e9 / sim["pose_rate_hz"]))
    # Trials sit end to end on the job clock, one step apart, like simulation episodes.
    steps_per_trial = int(
        round((sim["settle_s"] + cfg["plan"]["time_limit_s"]) * sim["pose_rate_hz"])
    )
    trials: list[Trial] = []
    with atomic_path(out_mcap) as tmp:
        runlog = RunLog(tmp)
        episode = 0
        for pr in plans["pairs"]:
            goal = pr["goal"][:2]
            tr = Trial(pr["pair"], plans["method"], "no_path", goal[0], goal[1])
            if pr["status"] == "path":
                tr.path_length_m = float(pr["length_m"])
                tr.episode, tr.start_ns = episode, episode * (steps_per_trial + 1) * ns_per_step
                res = walk(
                    krock,
                    runlog,
                    hm,
                    np.array(pr["waypoints"])[:, :2],
                    goal,
                    cfg,
                    episode,
                    tr.start_ns,
                )
                res.pop("steps")
                for k, v in res.items():
                    setattr(tr, k, v)
                episode += 1
            trials.append(tr)
            log.info(
                "%s %s pair %d: %s in %s s (path %s m)",
                plans["map"],
                plans["method"],
                tr.pair,
                tr.outcome,
                tr.time_s,
                tr.path_length_m,
            )
        job = {
            "map": plans["map"],
            "method": plans["method"],
            "seed": int(plans.get("seed", 0)),
            "heightmap": hm.describe(),
            "code_version": code_version(),
            "pose_rate_hz": sim["pose_rate_hz"],
            "settle_s": sim["settle_s"],
            "drop_height_m": sim["drop_height_m"],
            "plan": {k: cfg["plan"][k] for k in TRIAL_KEYS},
        }
        runlog.meta("job", job)
        runlog.meta(
            "robot",
            {
                "urdf": rcfg["urdf"],
                "gait": rcfg["gait"],
                "geometry": robot.body_geometry(rcfg["urdf"]),
                "joint_names": list(krock.joint_names),
            },
        )
        runlog.meta("physics", physics)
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
                    "end_s": (t.time_s or 0.0) + sim["settle_s"],
                    "end_reason": t.outcome,
                }
                for t in trials
                if t.episode >= 0
            ],
        )
        runlog.meta("trials", [asdict(t) for t in trials])
        runlog.close()
    client.disconnect()
    write_json(
        out_json,
        {"map": plans["map"], "method": plans["method"], "trials": [asdict(t) for t in trials]},
    )
    return trials
