"""Navigation on oriented traversability maps: plans that say yes or no, walks in real
PyBullet that replan as they go, parameters chosen on walks, the benchmark's summary.

Oriented maps here are synthetic (built from a heightmap's geometry), so the planner's
tests do not depend on a trained model; the walking tests run the real gait and physics.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pytest
import yaml
from pybullet_utils.bullet_client import BulletClient

from conftest import copy_project, snakemake
from krocktrav import config
from krocktrav.data.poses import read_mcap
from krocktrav.errors import DataError
from krocktrav.files import read_json, write_json
from krocktrav.nav import lattice, navigate, planner, tune
from krocktrav.nav.bench import feasibility, make_pairs, reliability, summarise
from krocktrav.nav.lattice import build_lattice, plan_path
from krocktrav.nav.methods import tune_variants
from krocktrav.nav.planner import Planner, SuccessModel
from krocktrav.nav.record import log_summary_to_mlflow
from krocktrav.nav.terrain_cost import terrain_maps, terrain_probability
from krocktrav.nav.truth_maps import measure, to_grid
from krocktrav.nav.walk import PurePursuit, replanner, run_trials, walk
from krocktrav.sim import robot
from krocktrav.use import oriented_maps
from krocktrav.use.oriented_maps import OrientedMaps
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


# ------------------------------------------------------------------------ planner


def _wall_map(gap=(2.0, 3.5), res=0.02) -> Heightmap:
    """18 x 12 m (origin (-3, 2)), a 40 cm wall across x = 6..6.2 m with a gap in y."""
    nx, ny = int(round(18 / res)) + 1, int(round(12 / res)) + 1
    h = np.zeros((ny, nx), np.float32)
    x = -3 + np.arange(nx) * res
    y = 2 + np.arange(ny) * res
    wall = (x >= 6.0) & (x <= 6.2)
    h[:, wall] = 0.4
    if gap is not None:
        h[(y >= 2 + gap[0]) & (y <= 2 + gap[1])][:, wall] = 0.0
        rows = (y >= 2 + gap[0]) & (y <= 2 + gap[1])
        h[np.ix_(rows, wall)] = 0.0
    return Heightmap(h, res, (-3.0, 2.0))


def _synthetic_maps(hm: Heightmap, stride: int = 5, k: int = 16, reach: float = 0.6):
    """Oriented maps without a model: 0.05 where the strip ahead of the pose (reach m
    long, 0.4 m wide) touches ground over 5 cm, else 0.95; unknown where it leaves the
    map."""
    res = hm.resolution
    rows, cols = np.arange(0, hm.shape[0], stride), np.arange(0, hm.shape[1], stride)
    xs, ys = hm.origin[0] + cols * res, hm.origin[1] + rows * res
    X, Y = np.meshgrid(xs, ys)
    s, lat = np.meshgrid(np.linspace(0, reach, 13), np.linspace(-0.2, 0.2, 5))
    high = hm.heights > 0.05
    probs = np.empty((k, len(ys), len(xs)), np.float32)
    for kk in range(k):
        th = 2 * np.pi * kk / k
        c = np.rint(
            (X[..., None] + (s * np.cos(th) - lat * np.sin(th)).ravel() - hm.origin[0]) / res
        )
        r = np.rint(
            (Y[..., None] + (s * np.sin(th) + lat * np.cos(th)).ravel() - hm.origin[1]) / res
        )
        off = ((c < 0) | (c >= hm.shape[1]) | (r < 0) | (r >= hm.shape[0])).any(-1)
        ci = np.clip(c, 0, hm.shape[1] - 1).astype(int)
        ri = np.clip(r, 0, hm.shape[0] - 1).astype(int)
        p = np.where(high[ri, ci].any(-1), 0.05, 0.95).astype(np.float32)
        p[off] = np.nan
        probs[kk] = p
    return OrientedMaps(probs, 2 * np.pi * np.arange(k) / k, xs, ys)


@pytest.fixture(scope="module")
def gap_world():
    hm = _wall_map()
    return hm, _synthetic_maps(hm)


def _max_curvature(waypoints) -> float:
    w = np.asarray(waypoints)
    ds = np.linalg.norm(np.diff(w[:, :2], axis=0), axis=1)
    dyaw = np.abs((np.diff(w[:, 2]) + np.pi) % (2 * np.pi) - np.pi)
    ok = ds > 1e-6
    return float((dyaw[ok] / ds[ok]).max())


def test_plan_goes_through_the_gap_within_the_turning_radius(gap_world):
    hm, maps = gap_world
    pc = _cfg()["plan"]
    lat = build_lattice(maps, pc)
    start, goal = (1.0, 8.0, 0.0), (11.0, 8.0)
    res = plan_path(lat, start, goal, pc)
    assert res.status == "path", res.reason
    w = np.array(res.waypoints)
    assert w[0, :2] == pytest.approx(start[:2]) and w[-1, :2] == pytest.approx(goal)
    at_wall = w[(w[:, 0] > 5.9) & (w[:, 0] < 6.3)]
    assert len(at_wall) and ((at_wall[:, 1] > 4.0) & (at_wall[:, 1] < 5.5)).all()
    assert res.min_probability == pytest.approx(0.95)
    assert res.length_m > math.dist(start[:2], goal) + 0.5  # a detour
    assert res.path_probability == pytest.approx(0.95 ** (res.length_m * 1.5), rel=0.05)
    # Arcs no tighter than the configured radius (the rounding to the grid aside).
    assert _max_curvature(res.waypoints) <= 1.0 / pc["turn_radius_m"] * 1.25
    # Without the gap the only way is through the wall (p = 0.05): a path, at a cost.
    walled = build_lattice(_synthetic_maps(_wall_map(gap=None)), pc)
    blocked = plan_path(walled, start, goal, pc)
    assert blocked.status == "path" and blocked.min_probability == pytest.approx(0.05)
    assert blocked.cost > res.cost and blocked.path_probability < 0.1


def test_turning_radius_shapes_a_u_turn():
    """Facing away from the goal on open ground: the path loops with the gait's radius;
    with a free start heading the robot is placed facing the goal instead."""
    hm = Heightmap(np.zeros((301, 451), np.float32), 0.04, (0.0, 0.0))  # 18 x 12 m
    maps = _synthetic_maps(hm, stride=3)
    pc = {**_cfg()["plan"], "start_heading": "fixed"}
    lat = build_lattice(maps, pc)
    start, goal = (9.0, 6.0, math.pi), (12.0, 6.0)
    res = plan_path(lat, start, goal, pc)
    assert res.status == "path"
    w = np.array(res.waypoints)
    assert w[0, 2] == pytest.approx(math.pi)  # leaves facing away
    # Turning round takes a loop at least about 2 radii wide.
    assert np.ptp(w[:, 1]) >= 2 * pc["turn_radius_m"] * 0.9
    assert _max_curvature(res.waypoints) <= 1.0 / pc["turn_radius_m"] * 1.25
    # With a tighter radius the loop is smaller.
    tight = plan_path(build_lattice(maps, {**pc, "turn_radius_m": 1.0}), start, goal, pc)
    assert tight.status == "path" and tight.length_m < res.length_m
    free = plan_path(lat, start, goal, {**pc, "start_heading": "free"})
    assert free.waypoints[0][2] == pytest.approx(0.0)
    assert free.length_m == pytest.approx(3.0, abs=0.15)


def test_no_path_is_an_answer(gap_world):
    hm, maps = gap_world
    pc = _cfg()["plan"]
    probs = maps.probs.copy()
    col = np.searchsorted(maps.xs, 6.0)
    probs[:, :, col - 2 : col + 2] = np.nan  # unknown band across the map
    cut = OrientedMaps(probs, maps.headings_rad, maps.xs, maps.ys)
    lat = build_lattice(cut, pc)
    res = plan_path(lat, (1.0, 8.0, 0.0), (11.0, 8.0), pc)
    assert res.status == "no path" and "reaches the goal" in res.reason
    assert res.waypoints == [] and res.length_m is None
    assert "unknown" in plan_path(lat, (6.0, 8.0, 0.0), (11.0, 8.0), pc).reason
    assert "off the maps' grid" in plan_path(lat, (1.0, 8.0, 0.0), (40.0, 8.0), pc).reason


def test_edge_cost_is_length_and_log_probability():
    k, ny, nx = 8, 20, 30
    for p in (0.9, 0.5, 1e-6):
        maps = OrientedMaps(
            np.full((k, ny, nx), p, np.float32),
            2 * np.pi * np.arange(k) / k,
            np.arange(nx) * 0.1,
            np.arange(ny) * 0.1,
        )
        pc = _cfg()["plan"]
        lat = build_lattice(maps, pc)
        src = int(lat.node(0, 10, 5))
        row = lat.graph.getrow(src)
        straight = int(lat.node(0, 10, 10))  # 0.5 m ahead at heading 0
        cost = row.toarray()[0, straight]
        c = pc["cost"]
        nlog = -math.log(max(p, c["floor"]))
        assert cost == pytest.approx(
            0.5 * (c["length"] + c["failure_m"] * c["windows_per_m"] * nlog), rel=1e-5
        )
        # Three moves from every state whose moves stay on the grid; none off it.
        assert row.nnz == 3
        assert lat.graph.getrow(int(lat.node(0, 10, nx - 2))).nnz == 0


def test_oriented_maps_files_round_trip(tmp_path, gap_world):
    _, maps = gap_world
    oriented_maps.save(maps, tmp_path, map="gap", method="synthetic")
    back = oriented_maps.load_dir(tmp_path)
    assert np.array_equal(back.probs, maps.probs, equal_nan=True)
    assert np.allclose(back.xs, maps.xs) and np.allclose(back.ys, maps.ys)
    assert back.info["map"] == "gap"
    assert np.array_equal(np.load(tmp_path / "min.npy"), maps.probs.min(0), equal_nan=True)
    bad = read_json(tmp_path / "travmap.json")
    del bad["origin_m"]
    write_json(tmp_path / "bad.json", bad)
    with pytest.raises(DataError, match="bad.json.*origin_m"):
        oriented_maps.load(tmp_path / "headings.npy", tmp_path / "bad.json")
    with pytest.raises(DataError, match="headings must be 2 pi k / K"):
        OrientedMaps(maps.probs, maps.headings_rad + 0.1, maps.xs, maps.ys)


def test_terrain_only_probability_follows_the_measured_limits():
    res = 0.02
    n = 301
    x = np.arange(n) * res
    h = np.zeros((n, n), np.float32)
    h[:, 150:] = (x[150:] - x[150]) * math.tan(math.radians(20))  # 20 deg slope, right half
    h[:100, 60:] = np.where(np.arange(60, n) >= 90, 0.10, 0.0)[None, :] + h[:100, 60:]  # 10 cm step
    h[200:, 60:] += np.where(np.arange(60, n) >= 90, 0.03, 0.0)[None, :]  # 3 cm step
    hm = Heightmap(h, res, (0.0, 0.0))
    tc = _cfg()["plan"]["terrain"]
    p = terrain_probability(hm, tc)
    assert np.isnan(p[:, :5]).all() and np.isnan(p[-5:, :]).all()  # footprint off the map
    assert p[150, 30] == 1.0  # flat
    assert p[150, 250] == 0.0  # 20 deg
    assert p[50, 90] == 0.0  # next to a 10 cm step
    assert p[250, 90] == 1.0  # a 3 cm step is crossed
    om = terrain_maps(hm, tc, stride_px=5, headings=8)
    assert om.probs.shape == (8, 61, 61)
    assert np.array_equal(om.probs[3], p[::5, ::5], equal_nan=True)


def test_plans_keep_inside_where_a_walk_may_go():
    """The terrain cost is known to half its footprint from the map's edge, so its plans
    could run closer to the edge than a walk may go (simulation.edge_margin_m: left_map).
    Cut to that margin, the maps take no plan there; the clearance keeps plans
    clearance_m further in."""
    hm = _flat_map(nx=301, ny=201)  # 6 x 4 m, origin (-1, -2)
    cfg = _cfg()
    pc, margin = cfg["plan"], cfg["simulation"]["edge_margin_m"]
    maps = terrain_maps(hm, pc["terrain"], stride_px=5, headings=16)
    cut = planner.inside_walk(maps, hm, margin)
    assert np.isnan(cut.probs[:, 0]).all() and np.isnan(cut.probs[:, :, -1]).all()
    assert np.array_equal(cut.probs[:, 20, 20], maps.probs[:, 20, 20])  # inside: as it was
    assert planner.inside_walk(None, hm, margin) is None

    ymin = hm.bounds[2]

    def plan(m, y):
        return plan_path(build_lattice(m, pc), (0.0, ymin + y, 0.0), (4.0, ymin + y), pc)

    def closest_to_edge(res):
        w = np.array(res.waypoints)
        return hm.distance_to_edge(w[:, 0], w[:, 1]).min()

    near = plan(maps, 0.55)  # uncut: a path 0.55 m from the edge, a walk's end nearby
    assert near.status == "path" and closest_to_edge(near) < margin + pc["clearance_m"]
    refused = plan(cut, 0.55)
    assert refused.status == "no path" and "unknown" in refused.reason
    inside = plan(cut, 0.8)
    assert inside.status == "path"
    assert closest_to_edge(inside) >= margin + pc["clearance_m"] - maps.spacing_m


def test_the_plan_walks_through_the_gap_where_the_line_stops(gap_world):
    """The loop closed in real physics: the planned path reaches the goal; the straight
    line runs into the 40 cm wall."""
    hm, maps = gap_world
    cfg = _cfg(time_limit_s=50.0)
    pc = cfg["plan"]
    start, goal = (1.0, 8.0, 0.0), (11.0, 8.0)
    planned = plan_path(build_lattice(maps, pc), start, goal, pc)
    c, k = _sim(hm)
    res = walk(k, None, hm, np.array(planned.waypoints)[:, :2], goal, cfg)
    line = walk(k, None, hm, np.array([start[:2], goal]), goal, cfg)
    c.disconnect()
    assert res["outcome"] == "reached", res
    assert res["max_deviation_m"] < 0.5
    assert line["outcome"] in ("stuck", "flipped"), line
    assert line["final_distance_m"] > 4.0


def test_truth_maps_measure_the_wall_in_the_simulator():
    """Ground-truth maps: Krock dropped at each coarse pose walks the label window; in
    front of a 40 cm wall it does not advance, facing away it does."""
    h = np.zeros((51, 201), np.float32)  # 4 x 1 m, wall across x = 2.0..2.08 m
    h[:, 100:105] = 0.4
    hm = Heightmap(h, 0.02, (0.0, 0.0))
    cfg = _cfg(truth={"stride_m": 0.5, "headings": 2})
    coarse = measure(cfg, hm, threshold_m=0.2)
    assert coarse.probs.shape == (2, 3, 9)
    east, west = coarse.probs[0, 1], coarse.probs[1, 1]  # y = 0.5 m; x = 0, 0.5 .. 4
    assert np.isnan(coarse.probs[:, [0, 2]]).all()  # the body would leave the map
    assert east[1] == 1.0 and east[3] == 0.0  # x = 0.5: room to walk; 1.5: the wall
    assert west[7] == 1.0 and np.isnan(west[:3]).all()  # facing away; off the map
    fine = to_grid(coarse, hm, stride_px=5, headings=4)
    assert fine.probs.shape == (4, 11, 41)
    # Nearest heading and pose: heading 0 of the fine grid at x = 1.5 m is the coarse one.
    assert fine.probs[0, 5, 15] == coarse.probs[0, 1, 3]


# ------------------------------------------------------------------------ benchmark


def test_pairs_are_seeded_and_cross_hard_ground(gap_world):
    hm, _ = gap_world
    pc = _cfg(pairs_per_map=6)["plan"]
    a = make_pairs(hm, "gap", pc)
    assert a == make_pairs(hm, "gap", pc)  # seeded
    assert a != make_pairs(hm, "gap", {**pc, "seed": 1})
    assert make_pairs(hm, "other", pc)["pairs"] != a["pairs"]  # the map name seeds too
    assert a["found"] == 6
    p = terrain_probability(hm, pc["terrain"])
    xmin, xmax, ymin, ymax = hm.bounds
    for pr in a["pairs"]:
        (sx, sy, yaw), (gx, gy) = pr["start"], pr["goal"]
        assert pc["min_distance_m"] <= math.dist((sx, sy), (gx, gy)) <= pc["max_distance_m"]
        assert yaw == pytest.approx(math.atan2(gy - sy, gx - sx))
        for x, y in ((sx, sy), (gx, gy)):
            assert min(x - xmin, xmax - x, y - ymin, ymax - y) >= pc["edge_margin_m"]
            c, r = hm.to_pixel(x, y)
            assert p[int(round(float(r))), int(round(float(c)))] >= pc["easy_above"]
        # The line crosses the wall (x = 6..6.2 m) outside the gap: hard ground.
        assert pr["line_min_terrain_probability"] < pc["hard_below"]
        assert min(sx, gx) < 6.0 < max(sx, gx)
    flat = Heightmap(np.zeros((301, 301), np.float32), 0.02)
    none = make_pairs(flat, "flat", pc)
    assert none["found"] == 0 and none["requested"] == 6 and none["pairs"] == []


def _trials_file(tmp_path, method, outcomes, walked=None, predicted=None, map_name="m1"):
    """A trials file: outcome per pair; `walked` the walks' outcomes (default: the
    outcome where it is a walk's, else none)."""
    walked = walked or [o if o not in ("refused", "no_path") else None for o in outcomes]
    trials = [
        {
            "pair": i,
            "outcome": o,
            "walked_outcome": walked[i],
            "predicted_success": None if predicted is None else predicted[i],
            "time_s": 10.0 if o == "reached" else None,
            "walked_m": 4.0 if walked[i] else None,
            "distance_m": 3.0,
            "variant": 0,
        }
        for i, o in enumerate(outcomes)
    ]
    p = tmp_path / f"{method}_{map_name}.json"
    write_json(p, {"map": map_name, "method": method, "trials": trials})
    return str(p)


def test_summary_classes_refusals_spl_calibration_and_mlflow(tmp_path):
    """Ten pairs: 0-5 feasible (some walk reached), 6-8 infeasible (three walks failed,
    none reached), 9 unknown (one walk)."""
    R, S, N, G, F = "reached", "stuck", "refused", "gave_up", "flipped"
    net = [R, R, R, R, R, N, N, G, N, "no_path"]
    net_walk = [R, R, R, R, R, R, S, S, F, None]  # refused plans walked by network_open
    files = [
        _trials_file(tmp_path, "network", net, walked=[R, R, R, R, R, None, None, G, None, None]),
        _trials_file(
            tmp_path,
            "network_open",
            [R, R, R, R, R, N, N, S, N, "no_path"],
            walked=net_walk,
            predicted=[0.9, 0.9, 0.9, 0.8, 0.8, 0.3, 0.1, 0.2, 0.1, None],
        ),
        _trials_file(tmp_path, "terrain", [R, R, S, S, R, S, S, S, S, "no_path"]),
        _trials_file(tmp_path, "straight", [R, S, S, S, S, S, F, S, S, S]),
    ]
    s = summarise(files, str(tmp_path / "s.json"), str(tmp_path / "s.csv"), min_walks=3)
    assert s["classes"] == {"feasible": 6, "infeasible": 3, "unknown": 1}
    rows = {(r["method"], r["map"]): r for r in s["rows"]}
    n = rows[("network", "all")]
    assert n["success_feasible"]["k"] == 5 and n["success_feasible"]["n"] == 6
    # Wilson 95 % interval of 5 / 6 (textbook value 0.436 .. 0.970).
    assert n["success_feasible"]["lo"] == pytest.approx(0.4365, abs=1e-3)
    assert n["correct_refusal"]["rate"] == 1.0  # refused 6 and 8, gave up on 7
    assert n["false_refusal"]["rate"] == pytest.approx(1 / 6)  # pair 5 was reachable
    assert n["score"]["rate"] == pytest.approx(8 / 9)
    assert n["spl"] == pytest.approx(5 / 6 * 3.0 / 4.0)
    assert n["gave_up"] == 1 and n["refused"] == 3
    t = rows[("terrain", "all")]
    assert t["score"]["rate"] == pytest.approx(3 / 9) and t["correct_refusal"]["rate"] == 0.0
    gap = s["paired"]["network-terrain"]
    assert gap["pairs"] == 9 and gap["gap"] == pytest.approx(5 / 9)
    assert gap["gap_lo"] <= gap["gap"] <= gap["gap_hi"]
    assert gap["success_gap"] == pytest.approx(2 / 6)
    # Calibration over every walk with a prediction (refused plans walked included).
    o = rows[("network_open", "all")]
    assert o["reliability"]["n"] == 9
    pred = np.array([0.9, 0.9, 0.9, 0.8, 0.8, 0.3, 0.1, 0.2, 0.1])
    hit = np.array([1, 1, 1, 1, 1, 1, 0, 0, 0], float)
    assert o["ece"] == pytest.approx(reliability(pred, hit)["ece"])
    assert reliability(np.array([0.25, 0.75]), np.array([0.0, 1.0]))["ece"] == pytest.approx(0.25)
    csv_text = (tmp_path / "s.csv").read_text().splitlines()
    assert "success_feasible_lo" in csv_text[0] and len(csv_text) == 1 + 8

    import mlflow

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = mlflow.MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("plan-test", artifact_location=str(tmp_path / "artifacts"))
    run = client.create_run(exp)
    logged = log_summary_to_mlflow(str(tmp_path / "s.json"), uri, run.info.run_id)
    got = client.get_run(run.info.run_id).data.metrics
    assert got["plan_success_feasible_network"] == pytest.approx(5 / 6)
    assert got["plan_correct_refusal_network_m1"] == pytest.approx(1.0)
    assert got["plan_gap_network_vs_terrain"] == pytest.approx(5 / 9)
    assert got["plan_pairs_infeasible"] == 3
    assert set(logged) <= set(got)
    assert client.list_artifacts(run.info.run_id, "plan")[0].path == "plan/s.json"


def test_feasibility_needs_enough_walks():
    t = [{"map": "m", "pair": 0, "walked_outcome": o} for o in ("stuck", "flipped")]
    assert feasibility(t, 3) == {("m", 0): "unknown"}
    assert feasibility(t, 2) == {("m", 0): "infeasible"}
    assert feasibility(t + [{"map": "m", "pair": 0, "walked_outcome": "reached"}], 3) == {
        ("m", 0): "feasible"
    }


# ------------------------------------------------------------------ refusal and tuning


def test_a_plan_predicted_to_fail_is_refused_with_its_reason(gap_world):
    """Only through the wall (p = 0.05): the path exists, its predicted success is far
    below the threshold, so the answer is no path, the reason given and the path kept."""
    pc = _cfg()["plan"]
    walled = _synthetic_maps(_wall_map(gap=None))
    start, goal = (1.0, 8.0, 0.0), (11.0, 8.0)
    said = Planner(walled, pc, SuccessModel(), 0.3).plan(start, goal)
    assert said.status == "no path" and said.refused
    assert "below plan.min_success 0.300" in said.reason
    assert said.predicted_success < 0.05 and said.waypoints
    _, maps = gap_world
    yes = Planner(maps, pc, SuccessModel(), 0.3).plan(start, goal)
    assert yes.status == "path" and not yes.refused
    assert yes.predicted_success == pytest.approx(yes.path_probability)
    # The success model maps the path probability: Platt scaling, identity at (0, 1).
    assert SuccessModel(0.0, 1.0)(0.2) == pytest.approx(0.2)
    assert SuccessModel(1.0, 1.0)(0.5) == pytest.approx(1 / (1 + math.exp(-1)))
    # planner_for takes the tuned threshold unless the config fixes one.
    tuning = {
        "methods": {
            "network": {
                "cost": {"failure_m": 10.0},
                "calibration": {"a": 0.5, "b": 2.0},
                "min_success": 0.7,
            }
        }
    }
    auto = planner.planner_for(_cfg(), "network", maps, tuning)
    assert auto.min_success == 0.7 and auto.cfg["cost"]["failure_m"] == 10.0
    assert auto.success == SuccessModel(0.5, 2.0)
    fixed = planner.planner_for(_cfg(min_success=0.2), "network", maps, tuning)
    assert fixed.min_success == 0.2


def test_the_planner_reads_the_worst_heading_within_its_tolerance():
    """cost.heading_tolerance_deg: each heading's map takes the worst of its neighbours
    within the tolerance (whole steps, round the circle), unknown included; 0 keeps it."""
    k = 16  # 22.5 deg steps
    probs = np.full((k, 3, 4), 0.9, np.float32)
    probs[0, 1, 1] = 0.2
    probs[8, 2, 3] = np.nan
    maps = OrientedMaps(probs, 2 * np.pi * np.arange(k) / k, np.arange(4.0), np.arange(3.0))
    assert lattice.clear_of_obstacles(maps, 0.0, 0.0) is maps.probs
    out = lattice.clear_of_obstacles(maps, 0.0, 22.5)  # one step either side
    assert out[[15, 0, 1], 1, 1].tolist() == pytest.approx([0.2] * 3)
    assert out[[2, 14], 1, 1].tolist() == pytest.approx([0.9, 0.9])
    assert np.isnan(out[[7, 8, 9], 2, 3]).all() and np.isfinite(out[10, 2, 3])
    wide = lattice.clear_of_obstacles(maps, 0.0, 40.0)  # rounds to two steps
    assert wide[14, 1, 1] == pytest.approx(0.2) and wide[13, 1, 1] == pytest.approx(0.9)


def test_the_tuning_sweep_crosses_failure_cost_and_heading_tolerance():
    plan = _cfg(tune={"failure_m": [10.0, 40.0], "heading_tolerance_deg": [0.0, 22.5]})["plan"]
    net = tune_variants(plan, "network")
    assert [(v["failure_m"], v["heading_tolerance_deg"]) for v in net] == [
        (10.0, 0.0),
        (10.0, 22.5),
        (40.0, 0.0),
        (40.0, 22.5),
    ]
    # The terrain cost is the same at every heading: its first tolerance only.
    ter = tune_variants(plan, "terrain")
    assert [(v["failure_m"], v["heading_tolerance_deg"]) for v in ter] == [(10.0, 0.0), (40.0, 0.0)]


def test_tuning_fits_the_success_model_and_threshold_on_walks(tmp_path):
    """Walks whose success follows q^0.5 (the maps' path probability too pessimistic):
    Platt scaling recovers it, the threshold separates the outcomes, and the variant with
    more right decisions wins."""
    rng = np.random.default_rng(0)
    q = rng.uniform(0.01, 0.99, 400)
    hit = (rng.uniform(size=400) < np.sqrt(q)).astype(float)
    m = tune.fit_platt(q, hit)
    assert m.b < 1.0  # flatter than q itself
    assert reliability(m(q), hit)["ece"] < reliability(q, hit)["ece"]
    t, right = tune.choose_threshold(np.array([0.1, 0.2, 0.8, 0.9]), np.array([0, 0, 1, 1.0]))
    assert 0.2 < t <= 0.8 and right == 1.0
    files = []
    for map_name in ("train_a", "train_b"):
        trials = []
        for v in (0, 1):
            for i in range(20):
                qi = 0.05 + 0.045 * i
                reached = (qi > 0.5) if v == 0 else (i % 2 == 0)  # variant 0 is informative
                trials.append(
                    {
                        "pair": i,
                        "variant": v,
                        "path_probability": qi,
                        "walked_outcome": "reached" if reached else "stuck",
                    }
                )
        f = tmp_path / f"{map_name}.json"
        write_json(f, {"map": map_name, "method": "network", "tune": True, "trials": trials})
        files.append(str(f))
    cfg = _cfg(tune={"failure_m": [10.0, 40.0], "heading_tolerance_deg": [0.0]})
    res = tune.tune(files, cfg)
    net = res["methods"]["network"]
    assert net["variant"] == 0 and net["cost"] == {"failure_m": 10.0, "heading_tolerance_deg": 0}
    assert net["right_decisions"] == 1.0
    assert 0.2 < net["min_success"] < 0.8
    assert len(res["sweep"]) == 2
    with pytest.raises(DataError, match="not a tuning trials file"):
        write_json(tmp_path / "x.json", {"map": "m", "method": "network", "trials": []})
        tune.tune([str(tmp_path / "x.json")], cfg)


# ------------------------------------------------------------------ closed loop


def test_closed_loop_replans_round_the_wall_from_where_the_robot_is(gap_world):
    """Sent along the straight line into the wall, the closed-loop walk replans from its
    pose every replan_s and reaches the goal through the gap; with a threshold no plan
    can meet it gives up at the first replan instead of walking into the wall."""
    hm, maps = gap_world
    cfg = _cfg(time_limit_s=50.0, replan_s=2.0)
    pc = cfg["plan"]
    start, goal = (1.0, 6.0, 0.0), (11.0, 6.0)
    line = np.array([start[:2], goal])
    # The plan walked first: the straight line (into the wall), as a plan record.
    first = {"goal": list(goal), "waypoints": [[*start], [*goal, 0.0]], "cost": None}
    c, k = _sim(hm)
    paths = []
    ok = walk(k, None, hm, line, goal, cfg, replan=replanner(Planner(maps, pc), first, paths))
    paths_no = []
    strict = Planner(maps, pc, SuccessModel(), 0.999)
    no = walk(k, None, hm, line, goal, cfg, replan=replanner(strict, first, paths_no))
    c.disconnect()
    assert ok["outcome"] == "reached", ok
    assert len(ok["replans"]) >= 2 and paths[0]["action"] == "switch"
    # The rest of the line crosses the wall: predicted far below the plan round it.
    assert paths[0]["current_predicted_success"] < 0.05 < paths[0]["predicted_success"]
    new = np.array(paths[0]["path"])
    at_wall = new[(new[:, 0] > 5.9) & (new[:, 0] < 6.3)]
    assert len(at_wall) and ((at_wall[:, 1] > 4.0) & (at_wall[:, 1] < 5.5)).all()
    assert no["outcome"] == "gave_up" and len(no["replans"]) == 1
    assert paths_no[0]["action"] == "give up"
    assert no["time_s"] == pytest.approx(pc["replan_s"])


def _job_counts(stdout: str) -> dict[str, int]:
    """The 'Job stats' table of a Snakemake dry run."""
    lines = stdout.split("Job stats:")[1].splitlines()[3:]
    out = {}
    for line in lines:
        parts = line.split()
        if len(parts) != 2 or parts[0] == "total":
            break
        out[parts[0]] = int(parts[1])
    return out


def test_plan_rules_in_real_snakemake(tmp_path):
    """The navigation stage on the small config's test map with the terrain-only cost:
    tuning walks on a training map choose its threshold (no simulation campaign, no
    training; the MLflow store for the child runs); a change of the replan period reruns
    the walks, not the pairs or the tuning. (The small study runs these rules shadowed.)"""
    work = copy_project(tmp_path)
    override = {
        "results": "results/plan",
        "plan": {
            "methods": ["straight", "terrain", "terrain_open"],
            "pairs_per_map": 1,
            "tune": {"maps": ["small_bumps"], "pairs_per_map": 2, "failure_m": [20.0]},
        },
    }
    (work / "plan.yaml").write_text(yaml.safe_dump(override))
    args = ["plan_all", "--cores", "2", "--configfile", "tests/configs/small.yaml", "plan.yaml"]
    dry = snakemake(work, "-n", *args)
    assert dry.returncode == 0, dry.stdout[-3000:] + dry.stderr[-3000:]
    assert _job_counts(dry.stdout) == {
        "mlflow_init": 1,
        "terrain": 2,
        "plan_pairs": 2,
        "terrain_maps": 2,
        "plan_tune_walks": 1,
        "plan_tune": 1,
        "navigate": 3,
        "plan_summary": 1,
        "plan_figure": 1,
        "plan_gif": 1,
        "plan_all": 1,
    }
    run = snakemake(work, *args)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-5000:]
    out = work / "results/plan/plan"
    tuning = read_json(out / "tuning/terrain.json")
    assert set(tuning["methods"]) == {"terrain"}
    plans = read_json(out / "small_test/terrain/plans.json")
    assert plans["min_success"] == tuning["methods"]["terrain"]["min_success"]
    summary = read_json(out / "summary.json")
    assert {r["method"] for r in summary["rows"]} == {"straight", "terrain", "terrain_open"}
    assert all(r["pairs"] == 1 for r in summary["rows"])
    import mlflow

    client = mlflow.MlflowClient(f"sqlite:///{work}/results/plan/mlflow.db")
    bench = client.search_runs(["1"], "tags.`krocktrav.role` = 'plan-benchmark'")
    assert len(bench) == 1 and "plan_score_terrain" in bench[0].data.metrics
    assert bench[0].data.params["replan_s"] == "2.0"
    tuned = client.search_runs(["1"], "tags.`krocktrav.role` = 'plan-tuning'")
    assert len(tuned) == 1 and "terrain.min_success" in tuned[0].data.params
    assert tuning["methods"]["terrain"]["walks"] > 0
    df, meta = read_mcap(out / "small_test/terrain/trials.mcap")
    assert meta["job"]["map"] == "small_test" and len(meta["trials"]) == 1
    assert (out / "small_test/paths.png").stat().st_size > 10_000
    assert (out / "reliability.png").stat().st_size > 5_000
    from PIL import Image

    assert Image.open(out / "walk.gif").n_frames > 5
    override["plan"]["replan_s"] = 3.0
    (work / "plan.yaml").write_text(yaml.safe_dump(override))
    again = snakemake(work, "-n", *args)
    assert _job_counts(again.stdout) == {
        "navigate": 3,
        "plan_summary": 1,
        "plan_figure": 1,
        "plan_gif": 1,
        "plan_all": 1,
    }


def test_a_map_without_pairs_goes_through_every_step(tmp_path):
    """A map with no hard ground gets no pairs: plans, trials, summary and figure still
    come out (empty), not an error."""
    from krocktrav.nav.figures import paths_figure

    hm = _flat_map()
    hm.save(tmp_path / "flat.npy")
    cfg = _cfg(min_success=0.5)
    pairs = make_pairs(hm, "flat", cfg["plan"])
    assert pairs["found"] == 0
    write_json(tmp_path / "pairs.json", pairs)
    maps = terrain_maps(hm, cfg["plan"]["terrain"], 5, 8)
    oriented_maps.save(maps, tmp_path / "tm", map="flat", method="terrain")
    out = navigate.run(
        cfg,
        map_name="flat",
        method="terrain",
        heightmap=str(tmp_path / "flat.npy"),
        pairs_path=str(tmp_path / "pairs.json"),
        out_plans=str(tmp_path / "plans.json"),
        out_mcap=str(tmp_path / "t.mcap"),
        out_trials=str(tmp_path / "t.json"),
        maps_npy=str(tmp_path / "tm/headings.npy"),
        maps_info=str(tmp_path / "tm/travmap.json"),
    )
    assert read_json(tmp_path / "plans.json")["pairs"] == [] and out["trials"] == []
    s = summarise([str(tmp_path / "t.json")], str(tmp_path / "s.json"), str(tmp_path / "s.csv"))
    assert [(r["map"], r["pairs"], r["success"]) for r in s["rows"]] == [
        ("flat", 0, None),
        ("all", 0, None),
    ]
    paths_figure(
        str(tmp_path / "flat.npy"),
        str(tmp_path / "tm/headings.npy"),
        str(tmp_path / "tm/travmap.json"),
        [str(tmp_path / "plans.json")],
        [str(tmp_path / "t.mcap")],
        str(tmp_path / "paths.png"),
        trial_files=[str(tmp_path / "t.json")],
    )
    assert (tmp_path / "paths.png").stat().st_size > 5000
    with pytest.raises(DataError, match="min_success is 'auto' and no tuning file"):
        navigate.run(
            _cfg(),
            map_name="flat",
            method="terrain",
            heightmap=str(tmp_path / "flat.npy"),
            pairs_path=str(tmp_path / "pairs.json"),
            out_plans=str(tmp_path / "p2.json"),
            out_mcap=str(tmp_path / "t2.mcap"),
            out_trials=str(tmp_path / "t2.json"),
            maps_npy=str(tmp_path / "tm/headings.npy"),
            maps_info=str(tmp_path / "tm/travmap.json"),
        )
