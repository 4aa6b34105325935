"""Oriented patches: geometry, orientation, sub-pixel cutting, height at the pose."""

from __future__ import annotations

import numpy as np
import pandas as pd

from krocktrav.heightmap import Heightmap
from krocktrav.patches import cut, cut_loop, geometry, subsample

ROBOT = {"length_m": 0.5, "head_offset_m": 0.14}


def test_geometry_from_robot_and_calibration():
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    assert geo.behind_m == 0.36 and abs(geo.ahead_m - 0.84) < 1e-12
    assert geo.pixels == 61
    longer = geometry(ROBOT, {"max_advancement_m": 1.0}, 0.02)
    assert longer.pixels == 77  # 18 behind + 57 ahead + 1 is even: one more ahead


def test_vectorised_cut_equals_the_loop_on_a_non_square_map():
    rng = np.random.default_rng(0)
    hm = Heightmap(rng.normal(0, 0.1, (150, 221)), 0.03, (1.0, -2.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    n = 64
    x, y, yaw = rng.uniform(1.0, 7.6, n), rng.uniform(-2.0, 2.47, n), rng.uniform(-4, 4, n)
    fast, outside = cut(hm, x, y, yaw, geo)
    slow = cut_loop(hm, x, y, yaw, geo)
    assert fast.shape == (n, 61, 61) and fast.dtype == np.float32
    assert np.abs(fast - slow).max() < 1e-4
    assert (outside > 0).any() and (outside < 1).all()


def test_height_subtracted_at_the_pose_not_the_centre():
    # A plane rising along x: the pose pixel reads 0 whatever its absolute height.
    xs = np.arange(300) * 0.02
    hm = Heightmap(np.tile(0.5 + 0.1 * xs, (200, 1)), 0.02, (0.0, 0.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    p, _ = cut(hm, [3.011], [2.0], [0.0], geo)
    col = int(round(geo.pose_col))
    assert abs(p[0, 30, col]) < 1e-5
    # Heading +x: heights grow to the right of the patch (the robot moves left to right).
    assert p[0, 30, -1] > 0 > p[0, 30, 0]
    # Heading -x: the same slope now falls ahead.
    q, _ = cut(hm, [3.011], [2.0], [np.pi], geo)
    assert q[0, 30, -1] < 0 < q[0, 30, 0]


def test_wall_ahead_and_left_side_orientation():
    h = np.zeros((200, 300), np.float32)
    h[:, 200:205] = 0.3  # a wall across x = 4.0 m
    h[150:, :] += 0.05  # a small ledge on the robot's left (y > 3 m) when heading +x
    hm = Heightmap(h, 0.02, (0.0, 0.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    near, _ = cut(hm, [3.5], [2.9], [0.0], geo)
    far, _ = cut(hm, [2.0], [2.9], [0.0], geo)
    assert near[0].max() >= 0.29  # the wall 0.5 m ahead is inside the patch
    assert far[0].max() < 0.1  # 2 m ahead: beyond the patch
    assert near[0, 0, 5] > 0.04 and abs(near[0, -1, 5]) < 1e-6  # row 0 is the left side


def test_outside_pixels_filled_and_flagged():
    hm = Heightmap(np.ones((100, 100), np.float32), 0.02, (0.0, 0.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    p, outside = cut(hm, [1.9], [1.0], [0.0], geo, fill_m=-1.0)
    assert 0.2 < outside[0] < 0.9
    assert (p[0][:, -1] == -1.0).all() and (p[0][:, 0] == 0.0).all()


def test_subsample_keeps_one_pose_per_period_of_simulated_time():
    t = np.arange(0, 5.0, 0.02)
    df = pd.DataFrame({"map": "m", "seed": 0, "episode": np.repeat([0, 1], len(t)),
                       "t": np.tile(t, 2)})
    out = subsample(df, 10.0)
    assert len(out) == 2 * 50
    assert np.allclose(np.diff(out["t"][:50]), 0.1)
