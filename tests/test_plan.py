"""Planning on oriented traversability maps and walking plans in real PyBullet.

Oriented maps here are synthetic (built from a heightmap's geometry), so the planner's
tests do not depend on a trained model; the walking tests run the real gait and physics.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from krocktrav import config
from krocktrav.data.poses import read_mcap
from krocktrav.io import read_json, write_json
from krocktrav.sim import robot
from krocktrav.sim.walk import PurePursuit, run_trials, walk
from krocktrav.world.heightfield import add_heightfield
from krocktrav.world.heightmap import Heightmap


def _cfg(**plan) -> dict:
    return config.validate({"maps": {"train": ["a"], "test": ["b"]}, "plan": plan})


def _flat_map(nx: int = 301, ny: int = 251, res: float = 0.02) -> Heightmap:
    return Heightmap(np.zeros((ny, nx), np.float32), res, (-1.0, -2.0))


def _sim(hm: Heightmap) -> tuple[BulletClient, robot.Krock]:
    c = BulletClient(pybullet.DIRECT)
    robot.configure_physics(c)
    add_heightfield(c, hm)
    return c, robot.Krock(c, robot.DEFAULT_URDF)


# ------------------------------------------------------------------ heading and walking


def test_set_heading_turns_on_an_arc_not_in_place():
    """A 90 deg jump of the heading target: the robot gets there, but on an arc of metres
    (the gait steers by stride length only), at the rate benchmarks/robot_turning.py
    measured (11-12.5 deg/s)."""
    c = BulletClient(pybullet.DIRECT)
    robot.configure_physics(c)
    c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
    k = robot.Krock(c, robot.DEFAULT_URDF)
    k.reset(0.0, 0.0, 0.0, k.standing_height_m + 0.02)
    k.hold(0.5)
    k.step(2.5)
    p0, _ = k.pose()
    k.set_heading(math.pi / 2)
    assert k.heading_target == pytest.approx(math.pi / 2)
    yaws = []
    for _ in range(int(16 / 0.02)):
        k.step(0.02)
        yaws.append(pybullet.getEulerFromQuaternion(k.pose()[1])[2])
    p1, _ = k.pose()
    c.disconnect()
    stride = int(round(1 / robot.STRIDE_HZ / 0.02))
    yaw = np.convolve(np.unwrap(yaws), np.ones(stride) / stride, mode="valid")
    assert abs(yaw[-1] - math.pi / 2) < math.radians(
        8
    )  # settled on the new heading (after a ~10 deg overshoot)
    rate = np.diff(yaw) / 0.02
    assert rate.max() < math.radians(20)  # no turn in place
    assert math.dist(p0[:2], p1[:2]) > 3.0  # it walked metres meanwhile
    # Where it reached 80 deg it had moved over 1.5 m along the old heading and sideways.
    i = int(np.argmax(yaw > math.radians(80)))
    assert i > 0
    assert p1[1] - p0[1] > 1.5


def test_pure_pursuit_progress_does_not_skip_a_loop():
    # Out along y = 0, a loop back passing 0.3 m from the outbound leg, then on.
    path = np.array([[0, 0], [4, 0], [4, 2], [2, 2], [2, 0.3], [2, -2]], float)
    pp = PurePursuit(path, lookahead_m=0.5)
    pp.target(2.0, 0.1)  # on the outbound leg, near the return leg
    assert pp.progress_m == pytest.approx(2.0, abs=1e-9)
    tx, ty = pp.target(2.2, 0.05)
    assert (tx, ty) == pytest.approx((2.7, 0.0))
    assert pp.point_at(100.0) == pytest.approx(path[-1])


def test_walks_an_arc_to_the_goal():
    """The planner's tightest arc (2.5 m radius, 90 deg) and on: reached, close to the path."""
    hm = _flat_map(nx=451, ny=451)
    c, k = _sim(hm)
    a = np.linspace(0, math.pi / 2, 40)
    path = np.c_[-0.2 + 2.5 * np.sin(a), -1.4 + 2.5 * (1 - np.cos(a))]
    path = np.vstack([path, [2.3, 4.0]])
    res = walk(k, None, hm, path, path[-1], _cfg())
    c.disconnect()
    assert res["outcome"] == "reached"
    assert res["final_distance_m"] <= 0.3
    assert res["max_deviation_m"] < 0.4
    assert 0.25 < res["walked_m"] / res["time_s"] < 0.45  # the gait's speed


def test_wall_stops_a_straight_walk():
    """A 40 cm wall across the line (README: never crossed): not reached, and the
    outcome names why (stuck, flipped or timeout), in simulated time."""
    hm = _flat_map(nx=301, ny=151)
    h = hm.heights.copy()
    h[:, 150:158] = 0.4  # x from 2.0 to 2.14 m
    hm = Heightmap(h, hm.resolution, hm.origin)
    c, k = _sim(hm)
    cfg = _cfg(time_limit_s=20.0)
    res = walk(k, None, hm, np.array([[0.0, -0.5], [4.5, -0.5]]), (4.5, -0.5), cfg)
    c.disconnect()
    assert res["outcome"] in ("stuck", "flipped", "timeout")
    assert res["outcome"] == "stuck"  # the robot stalls at the wall
    assert res["time_s"] < 20.0
    assert res["final_distance_m"] > 2.0


def _plans(tmp_path, pairs) -> str:
    p = tmp_path / "plans.json"
    write_json(p, {"map": "flat", "method": "network", "pairs": pairs})
    return str(p)


def test_trials_are_logged_to_mcap_like_every_run(tmp_path):
    hm = _flat_map()
    hm.save(tmp_path / "flat.npy")
    pairs = [
        {
            "pair": 0,
            "status": "path",
            "start": [0.0, 0.0, 0.0],
            "goal": [1.5, 0.5],
            "length_m": 1.58,
            "waypoints": [[0.0, 0.0, 0.0], [1.5, 0.5, 0.32]],
        },
        {"pair": 1, "status": "no path", "start": [0.0, 0.0, 0.0], "goal": [3.0, 2.0]},
    ]
    plans = _plans(tmp_path, pairs)
    cfg = _cfg(time_limit_s=15.0)
    outs = []
    for run in ("a", "b"):
        mcap, js = tmp_path / f"{run}.mcap", tmp_path / f"{run}.json"
        trials = run_trials(cfg, str(tmp_path / "flat.npy"), plans, str(mcap), str(js))
        outs.append(mcap.read_bytes())
    assert outs[0] == outs[1]  # same config and plans -> same bytes
    assert [t.outcome for t in trials] == ["reached", "no_path"]
    df, meta = read_mcap(tmp_path / "a.mcap")
    assert [e["end_reason"] for e in meta["episodes"]] == ["reached"]
    assert [t["outcome"] for t in meta["trials"]] == ["reached", "no_path"]
    assert meta["job"]["method"] == "network"
    assert set(df["episode"]) == {0}
    # Poses in simulated time at the pose rate, settling included, ending at the goal.
    dt = 1 / cfg["simulation"]["pose_rate_hz"]
    assert np.allclose(np.diff(df["t"]), dt)
    assert df["t"].iloc[-1] == pytest.approx(cfg["simulation"]["settle_s"] + trials[0].time_s)
    end = df.iloc[-1]
    assert math.hypot(end.x - 1.5, end.y - 0.5) <= cfg["plan"]["tolerance_m"]
    out = read_json(tmp_path / "a.json")
    assert out["trials"][1]["outcome"] == "no_path" and out["trials"][1]["time_s"] is None
