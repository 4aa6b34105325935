"""Krock model and gait in real PyBullet: geometry, rest, flat walking, determinism, climbing.

The 100-episode fall check and the full climbing table are in benchmarks/robot_scenarios.py;
here a seeded subset and the limits stated in robots/krock/README.md.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from krocktrav.sim.body import body_geometry, gait_footprint
from krocktrav.sim.robot import (
    GAITS,
    PHYSICS_DT,
    Krock,
    configure_physics,
)

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "robots/krock/krock.urdf"


def _scenarios():
    spec = importlib.util.spec_from_file_location(
        "robot_scenarios", ROOT / "benchmarks/robot_scenarios.py"
    )
    mod = importlib.util.module_from_spec(spec)
    sys.modules["robot_scenarios"] = mod  # dataclasses look their module up here
    spec.loader.exec_module(mod)
    return mod


S = _scenarios()


def _flat(gait: str = "normal") -> tuple[BulletClient, Krock]:
    c = BulletClient(pybullet.DIRECT)
    configure_physics(c)
    c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
    return c, Krock(c, str(URDF), gait=gait)


def _yaw(q) -> float:
    x, y, z, w = q
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def test_urdf_loads_without_warnings(capfd):
    c = BulletClient(pybullet.DIRECT)
    c.loadURDF(str(URDF), flags=c.URDF_USE_INERTIA_FROM_FILE)
    c.disconnect()
    out = capfd.readouterr()
    text = (out.out + out.err).lower()
    assert "warning" not in text and "error" not in text, text


def test_body_geometry_is_measured():
    g = body_geometry(URDF)
    # Head tip -> hind end of the hind girdle: 0.14 + 0.05 + 0.246 + 0.05 + half a girdle.
    assert 0.50 <= g["length_m"] <= 0.56
    assert g["head_offset_m"] == pytest.approx(0.14, abs=0.002)
    assert g["length_m"] < 0.85  # the seed's 0.85 m includes the removed tail
    assert g["mass_kg"] == pytest.approx(4.537, abs=1e-6)
    assert g["num_joints"] == 18


def test_configure_physics_is_json_able():
    import json

    c = BulletClient(pybullet.DIRECT)
    s = configure_physics(c)
    c.disconnect()
    assert json.loads(json.dumps(s)) == s
    assert s["timestep_s"] == PHYSICS_DT


def test_rest_without_jitter():
    c, k = _flat()
    k.reset(1.0, -2.0, 0.7, k.standing_height_m + 0.02)
    k.hold(3.0)
    p0, q0 = k.pose()
    k.hold(1.0)
    p1, q1 = k.pose()
    _, _, v = k.joint_state()
    c.disconnect()
    assert np.abs(v).max() < 0.02
    assert np.linalg.norm(p1 - p0) < 1e-3
    assert abs(_wrap(_yaw(q1) - 0.7)) < math.radians(1)
    assert p1[2] == pytest.approx(k.standing_height_m, abs=0.01)


def test_body_heights_of_the_three_gaits():
    clear = {}
    for gait in GAITS:
        c, k = _flat(gait)
        k.reset(0, 0, 0, k.standing_height_m + 0.02)
        k.hold(2.0)
        # Ground clearance: lowest point of the body links (girdles, head, trunk).
        lows = [
            c.getAABB(k.body, j)[0][2]
            for j in (-1, k.link_index["trunk"], k.link_index["hind_girdle"])
        ]
        clear[gait] = min(lows)
        c.disconnect()
    assert clear["low"] < clear["normal"] < clear["high"]
    assert clear["normal"] == pytest.approx(0.16, abs=0.01)


@pytest.mark.parametrize("gait", ["low", "normal", "high"])
def test_flat_speed_and_heading(gait):
    c, k = _flat(gait)
    yaw = 0.9
    k.reset(0.5, 0.5, yaw, k.standing_height_m + 0.02)
    k.hold(1.0)
    p0, _ = k.pose()
    heads = []
    for _ in range(500):
        k.step(0.02)
        heads.append(k._heading())
    p1, _ = k.pose()
    c.disconnect()
    d = p1 - p0
    speed = (d[0] * math.cos(yaw) + d[1] * math.sin(yaw)) / 10.0
    assert 0.30 <= speed <= 0.40, speed
    travel = _wrap(math.atan2(d[1], d[0]) - yaw)
    assert abs(math.degrees(travel)) <= 5.0
    # Mean body heading over the last stride (the girdles swing with the spine wave).
    last = _wrap(np.array(heads[-62:]) - yaw).mean()
    assert abs(math.degrees(last)) <= 5.0


def _trajectory(seconds: float = 3.0) -> np.ndarray:
    c, k = _flat()
    k.reset(0.0, 0.0, 0.3, k.standing_height_m + 0.05)
    k.hold(0.5)
    rows = []
    for _ in range(int(seconds * 50)):
        k.step(0.02)
        p, q = k.pose()
        rows.append(np.concatenate([p, q, k.joint_state()[1]]))
    c.disconnect()
    return np.array(rows)


def test_deterministic_bit_identical():
    a, b = _trajectory(), _trajectory()
    assert a.tobytes() == b.tobytes()


def test_a_reset_in_one_process_is_repeatable():
    """The same pose, walked again in the same world after other episodes (one left lying
    on its back, so contacts and motor state differ), gives the same bytes: Krock.reset
    restores every state the next steps read (issue 21 measured differing re-runs with a
    reset of its own)."""
    from krocktrav.sim.session import open_session
    from krocktrav.world.heightmap import Heightmap

    rng = np.random.default_rng(3)
    h = np.cumsum(np.cumsum(rng.normal(0, 0.004, (201, 201)), 0), 1).astype(np.float32)
    hm = Heightmap(h - h.mean(), 0.02)
    s = open_session(hm, {"urdf": str(URDF), "gait": "normal"}, tiles=False)
    c, k = s.client, s.krock

    def walk(x: float, y: float, yaw: float) -> bytes:
        k.reset(x, y, yaw, float(hm.height_at(x, y)) + k.standing_height_m + 0.02)
        k.hold(0.5)
        k.step(1.5)
        pos, orn = k.pose()
        return np.concatenate([pos, orn, k.joint_state()[1]]).tobytes()

    try:
        first = walk(2.0, 2.0, 0.3)
        walk(1.5, 2.5, -2.0)
        c.resetBasePositionAndOrientation(k.body, [2.0, 2.0, 0.5], [1.0, 0.0, 0.0, 0.0])
        for _ in range(100):  # left upside down in contact with the ground
            c.stepSimulation()
        assert walk(2.0, 2.0, 0.3) == first
    finally:
        s.close()


def test_two_clients_in_one_process_are_independent():
    c1, k1 = _flat()
    c2, k2 = _flat()
    for k in (k1, k2):
        k.reset(0, 0, 0, k.standing_height_m + 0.02)
    for _ in range(50):
        k1.step(0.02)
        k2.step(0.02)
    p1, p2 = k1.pose()[0], k2.pose()[0]
    c1.disconnect()
    c2.disconnect()
    assert p1.tobytes() == p2.tobytes()


def test_step_accepts_multiples_of_the_timestep_only():
    c, k = _flat()
    k.reset(0, 0, 0, k.standing_height_m + 0.02)
    k.step(PHYSICS_DT)
    k.step(0.02)
    k.step(0.1)
    assert k.t == pytest.approx(PHYSICS_DT + 0.12)
    with pytest.raises(ValueError):
        k.step(0.0123)
    names, q, v = k.joint_state()
    c.disconnect()
    assert len(names) == len(q) == len(v) == 18
    assert not any(n.startswith("head") for n in names)


def test_pose_is_the_front_girdle():
    c, k = _flat()
    k.reset(2.0, 3.0, 1.0, 0.5)
    p, q = k.pose()
    ls = c.getLinkState(k.body, k.link_index["trunk"], computeForwardKinematics=True)
    c.disconnect()
    assert p == pytest.approx([2.0, 3.0, 0.5], abs=1e-9)
    assert _yaw(q) == pytest.approx(1.0, abs=1e-9)
    # The front spine joint sits 0.05 m behind the pose reference, along the heading.
    joint = np.array(ls[4])
    assert np.linalg.norm(joint[:2] - (p[:2] - 0.05 * np.array([math.cos(1), math.sin(1)]))) < 1e-6


@pytest.mark.parametrize("seed", range(8))
def test_no_fall_seeded_flat(seed):
    fell, dist = S.fall_episode(seed, seconds=6.0)
    assert not fell
    assert dist > 1.5


@pytest.mark.parametrize("seed", range(3))
def test_no_fall_seeded_bumps(seed):
    fell, _ = S.fall_episode(seed, bumps=0.04, seconds=6.0)
    assert not fell


# Climbing limits of the normal gait, as stated in robots/krock/README.md.
CROSSES = [("step", 0.05), ("wall", 0.05), ("slope", 10), ("gap", 0.10)]
FAILS = [("step", 0.15), ("wall", 0.20), ("wall", 0.40), ("slope", 40), ("gap", 0.30)]


@pytest.mark.parametrize("kind,size", CROSSES)
def test_crosses(kind, size):
    r = S.run_scenario(kind, size)
    assert r.success, r


@pytest.mark.parametrize("kind,size", FAILS)
def test_does_not_cross(kind, size):
    r = S.run_scenario(kind, size)
    assert not r.success, r


def test_gait_footprint_covers_every_link_over_a_walk():
    """The patch footprint, measured over two strides, contains every link's collision
    shapes during a longer walk in another heading (the hind feet reach past the body)."""
    fp = gait_footprint(URDF)
    body = body_geometry(URDF)
    assert fp["measured_s"] >= 1 / fp["stride_hz"]  # at least one full stride
    # The hind feet sweep back past the hind girdle's end (0.39 m behind the pose).
    assert fp["behind_m"] > body["tail_offset_m"] + 0.05
    assert fp["rearmost_link"] in ("lh_lower", "rh_lower")
    assert fp["ahead_m"] >= body["head_offset_m"] and fp["left_m"] > body["body_width_m"] / 2
    c, k = _flat()
    yaw = math.pi / 2  # a quarter turn maps world-axis boxes onto world-axis boxes
    k.reset(0.3, -0.4, yaw, k.standing_height_m + 0.02)
    k.hold(1.0)
    k.step(2.5)  # the ramp-in and one more stride
    worst = np.zeros(4)  # behind, ahead, left, right
    rot = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
    for _ in range(300):  # 6 s
        k.step(0.02)
        p, _ = k.pose()
        for j in range(-1, c.getNumJoints(k.body)):
            lo, hi = (np.array(v) for v in c.getAABB(k.body, j))
            # The box's corners in the commanded-heading frame of the pose.
            corners = np.array([[a, b] for a in (lo[0], hi[0]) for b in (lo[1], hi[1])])
            fwd, left = rot @ (corners - p[:2]).T
            worst = np.maximum(worst, [-fwd.min(), fwd.max(), left.max(), -left.min()])
    c.disconnect()
    # 5 mm for a longer walk than the two measured strides.
    measured = np.array([fp["behind_m"], fp["ahead_m"], fp["left_m"], fp["right_m"]])
    assert (worst <= measured + 0.005).all(), (worst, measured)
    assert (worst >= measured - 0.03).all(), (worst, measured)  # and it is no loose bound
