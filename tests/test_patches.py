"""Oriented patches: geometry, orientation, sub-pixel cutting, height at the pose, run()."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from krocktrav.data.patches import cut, cut_loop, geometry, load, run, subsample, threshold_m
from krocktrav.files import write_json, write_parquet
from krocktrav.world.heightmap import Heightmap

# A footprint like calibration.json's: the body's reach behind, ahead and to the sides of
# the pose over a gait cycle.
ROBOT = {"behind_m": 0.36, "ahead_m": 0.14, "left_m": 0.3, "right_m": 0.3}
# Calibration-like p99 flat-ground advancements per window (results/small, ~0.33 m/s).
REACH = {1: 0.40, 2: 0.755, 3: 1.08}


def test_geometry_from_robot_and_calibration():
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    assert geo.behind_m == 0.36 and abs(geo.ahead_m - 0.84) < 1e-12
    assert geo.pixels == 61 and geo.pose_col == 18 and geo.pose_row == 30
    longer = geometry(ROBOT, {"max_advancement_m": 1.0}, 0.02)
    assert longer.pixels == 77  # 18 behind + 57 ahead + 1 is even: one more ahead
    assert longer.ahead_m >= 1.14 - 1e-12 and longer.required_ahead_m == pytest.approx(1.14)
    # Pixels follow the resolution: half the pixel size, about twice the side.
    fine = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.01)
    assert fine.pixels == 121 and fine.pose_col == 36
    with pytest.raises(ValueError, match="must be > 0"):
        geometry({**ROBOT, "behind_m": -0.04}, {"max_advancement_m": 0.7}, 0.02)
    # A body reaching farther sideways than the square's half width widens the square
    # (18 behind + 22 ahead + 1 = 41 px cover 0.40 m; 0.7 m needs 71 px).
    wide = geometry({**ROBOT, "left_m": 0.7}, {"max_advancement_m": 0.1}, 0.02)
    assert wide.pixels == 71 and wide.half_width_m >= 0.7 - 1e-12
    assert wide.behind_m >= 0.36 and wide.ahead_m >= 0.44 - 1e-12


def test_geometry_covers_the_reach_measured_on_terrain():
    """footprint.json (data.footprint) widens each side where the body reached farther on
    the training maps than on flat ground, and only there; a null quantile changes nothing."""
    flat = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    terrain = {"quantile": 0.99, "behind_m": 0.6, "ahead_m": 0.8, "side_m": 0.2}
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02, terrain)
    assert geo.required_behind_m == 0.6 and geo.pose_col == 30
    assert geo.required_ahead_m == pytest.approx(0.84)  # the flat reach is farther
    assert geo.pixels == 30 + 42 + 1 and geo.pixels > flat.pixels
    off = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02, {"quantile": None})
    assert off == flat


def test_vectorised_cut_equals_the_loop_on_a_non_square_map():
    rng = np.random.default_rng(0)
    hm = Heightmap(rng.normal(0, 0.1, (150, 221)), 0.03, (1.0, -2.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    n = 300  # more than one block of patches
    x, y, yaw = rng.uniform(1.0, 7.6, n), rng.uniform(-2.0, 2.47, n), rng.uniform(-4, 4, n)
    fast, outside = cut(hm, x, y, yaw, geo, fill_m=-0.5)
    slow = cut_loop(hm, x, y, yaw, geo, fill_m=-0.5)
    assert fast.shape == (n, 61, 61) and fast.dtype == np.float32
    assert np.abs(fast - slow).max() < 1e-4
    assert (outside > 0).any() and (outside < 1).all()
    # The flag is exactly the share of filled pixels (no map pixel is -0.5 by chance).
    assert np.allclose(outside, (slow == -0.5).mean(axis=(1, 2)))


def test_coarser_map_is_resampled_exactly_on_a_plane():
    # Bilinear interpolation reproduces a plane, so a 5 cm map cut at 2 cm must give the
    # plane's own values: heights relative to the pose = slope . offset.
    ys, xs = np.mgrid[0:81, 0:121] * 0.05
    hm = Heightmap(0.2 * xs - 0.1 * ys + 1.0, 0.05)
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    yaw = 0.7
    p, outside = cut(hm, [3.0], [2.0], [yaw], geo)
    S, L = geo.offsets()
    dx, dy = S * np.cos(yaw) - L * np.sin(yaw), S * np.sin(yaw) + L * np.cos(yaw)
    assert outside[0] == 0 and np.abs(p[0] - (0.2 * dx - 0.1 * dy)).max() < 1e-5


def test_height_subtracted_at_the_pose_not_the_centre():
    # A plane rising along x: the pose pixel reads 0 whatever its absolute height.
    xs = np.arange(300) * 0.02
    hm = Heightmap(np.tile(0.5 + 0.1 * xs, (200, 1)), 0.02, (0.0, 0.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    p, _ = cut(hm, [3.011], [2.0], [0.0], geo)
    assert abs(p[0, geo.pose_row, geo.pose_col]) < 1e-6
    centre = geo.pixels // 2
    assert p[0, centre, centre] > 0.02  # the patch centre is 12 px ahead, and higher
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


def wall_terrain() -> tuple[Heightmap, float, float]:
    """The seed's check: a 20 cm wall 0.75 m ahead of a robot at (2, 2) heading +x, and a
    4 cm one under its legs, 0.2 m behind the pose. Also used by docs/make_patch_figures."""
    h = np.zeros((201, 301), np.float32)
    xs = np.arange(301) * 0.02
    h[:, np.abs(xs - 2.75) < 0.03] = 0.20
    h[:, np.abs(xs - 1.80) < 0.03] = 0.04
    return Heightmap(h, 0.02), 2.75, 1.80


@pytest.mark.parametrize("window", [1, 2, 3])
def test_far_wall_enters_as_the_window_grows_near_one_always_inside(window):
    hm, far_x, near_x = wall_terrain()
    geo = geometry(ROBOT, {"max_advancement_m": REACH[window]}, 0.02)
    p, _ = cut(hm, [2.0], [2.0], [0.0], geo)
    s = geo.offsets()[0][geo.pose_row]  # metres ahead of the pose, per column
    mid = p[0, geo.pose_row]
    assert mid[np.abs(s - (near_x - 2.0)) < 0.02].max() == pytest.approx(0.04, abs=1e-5)
    assert (mid.max() > 0.19) == (window >= 2)  # reach 0.54 m at 1 s, 0.90 m at 2 s
    if window >= 2:
        assert mid[np.argmax(mid)] == pytest.approx(0.2) and s[np.argmax(mid)] > 0.7


def test_outside_pixels_filled_and_flagged():
    hm = Heightmap(np.ones((100, 100), np.float32), 0.02, (0.0, 0.0))
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    p, outside = cut(hm, [1.9], [1.0], [0.0], geo, fill_m=-1.0)
    # Columns 0..(99 - 77) are on the map: x = 1.9 - 0.36 + c * 0.02 <= 1.98.
    assert outside[0] == pytest.approx((61 - 23) / 61)
    assert (p[0][:, 23:] == -1.0).all() and (p[0][:, :23] == 0.0).all()
    inner, inner_out = cut(
        hm, [1.0], [1.0], [0.3], geometry(ROBOT, {"max_advancement_m": 0.1}, 0.02)
    )
    assert inner_out[0] == 0 and np.abs(inner[0]).max() < 1e-6


def test_bad_poses_raise_clearly():
    hm = Heightmap(np.zeros((50, 60), np.float32), 0.02)
    geo = geometry(ROBOT, {"max_advancement_m": 0.7}, 0.02)
    with pytest.raises(ValueError, match="outside the map"):
        cut(hm, [0.5, 1.3], [0.5, 0.5], [0.0, 0.0], geo)
    with pytest.raises(ValueError, match="NaN"):
        cut(hm, [0.5, np.nan], [0.5, 0.5], [0.0, 0.0], geo)
    empty, flags = cut(hm, [], [], [], geo)
    assert empty.shape == (0, 61, 61) and flags.shape == (0,)


def test_subsample_keeps_one_pose_per_period_of_simulated_time():
    t = np.arange(0, 5.0, 0.02)
    df = pd.DataFrame(
        {"map": "m", "seed": 0, "episode": np.repeat([0, 1], len(t)), "t": np.tile(t, 2)}
    )
    out = subsample(df, 10.0)
    assert len(out) == 2 * 50
    assert np.allclose(np.diff(out["t"][:50]), 0.1)
    assert len(subsample(df, 100.0)) == len(df)  # above the pose rate: every pose
    # Cleaning dropped each episode's ramp-in: sampling starts at its first clean pose
    # (2.36 s and 2.5 s), not at the next multiple of the period (2.4 s, 2.5 s).
    clean = df[df["t"] >= np.where(df["episode"] == 0, 2.36 - 1e-9, 2.5 - 1e-9)]
    out = subsample(clean, 2.5)
    for ep, first in [(0, 2.36), (1, 2.5)]:
        ts = out.loc[out["episode"] == ep, "t"].to_numpy()
        assert ts[0] == pytest.approx(first) and np.allclose(np.diff(ts), 0.4)


def test_threshold_default_from_calibration_and_override():
    cal = {"mean_advancement_m": 0.71, "max_advancement_m": 0.8, "window_s": 2.0}
    cfg = {"threshold_m": None, "threshold_fraction": 0.28}
    assert threshold_m(cfg, cal) == pytest.approx(0.1988)  # the reference's ~0.20 m
    assert threshold_m({**cfg, "threshold_m": 0.12}, cal) == 0.12
    with pytest.raises(ValueError, match="no sample could be traversable"):
        threshold_m({**cfg, "threshold_m": 0.9}, cal)


# --- run(): real files in, real files out -------------------------------------------------

CFG = {
    "patches": {
        "rate_hz": 10,
        "threshold_m": None,
        "threshold_fraction": 0.28,
        "fill_m": 0.0,
        "resolution_m": 0.02,
        "max_outside_fraction": 1.0,
    },
}
CAL = {
    "window_s": 2.0,
    "mean_advancement_m": 0.66,
    "max_advancement_m": 0.75,
    "steady_start_s": 2.3,
    "heading_window_s": 1.25,
    "footprint": ROBOT,
}


def _run_table(name: str, seed: int, x0: float, y0: float, yaw: float, n: int = 150):
    t = np.arange(n) * 0.02 + 1.0
    return pd.DataFrame(
        {
            "map": name,
            "seed": np.int32(seed),
            "episode": np.int32(0),
            "t": t,
            "x": x0 + 0.3 * (t - 1) * np.cos(yaw),
            "y": y0 + 0.3 * (t - 1) * np.sin(yaw),
            "z": 0.1,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": yaw + 0.1 * np.sin(5 * t),  # the body axis swings; the heading does not
            "heading": yaw,
            "advancement": np.linspace(-0.1, 0.6, n),
            "failure": np.arange(n) >= n - 20,  # the last 0.4 s reach a flip
        }
    )


def make_inputs(tmp_path, name="m"):
    rng = np.random.default_rng(3)
    hm = Heightmap(rng.normal(0, 0.05, (151, 201)).astype(np.float32), 0.02, (0.0, 0.0))
    hm.save(tmp_path / f"{name}.npy")
    write_json(tmp_path / "calibration.json", CAL)
    runs = [tmp_path / f"{name}_{i}.parquet" for i in range(3)]
    write_parquet(runs[0], _run_table(name, 0, 0.8, 1.5, 0.0))
    off = _run_table(name, 1, 3.5, 1.0, 0.2)  # walks off the 4 m map: counted, not cut
    write_parquet(runs[1], off)
    write_parquet(runs[2], off.iloc[:0])  # an empty run: counted
    # What cleaning counted per episode (advancement .drops.json): one run flipped.
    counts = {"rows_in": 200, "settle": 50, "ramp_in": 0, "flipped": 0, "edge": 0}
    counts |= {"window_past_end": 0, "rows_out": 150, "failure_window": 0}
    for i, end in enumerate(("flipped", "edge", "time")):
        episode = {"map": name, "seed": i, "episode": 0, "end_reason": end, **counts}
        write_json(tmp_path / f"{name}_{i}.drops.json", {"episodes": [episode]})
    return hm, runs


def drops(tmp_path, name="m"):
    return [str(tmp_path / f"{name}_{i}.drops.json") for i in range(3)]


def test_run_writes_labelled_patches_and_counts_every_skip(tmp_path):
    hm, runs = make_inputs(tmp_path)
    info = run(
        CFG,
        str(tmp_path / "m.npy"),
        [str(r) for r in runs],
        str(tmp_path / "calibration.json"),
        str(tmp_path / "out"),
        drops(tmp_path),
    )
    patches, samples = load(tmp_path / "out")
    geo = json.loads((tmp_path / "out/geometry.json").read_text())
    assert info == geo and geo["pixels"] == patches.shape[1] == patches.shape[2]
    assert isinstance(patches, np.memmap) and len(patches) == len(samples) == geo["samples"]
    off = _run_table("m", 1, 3.5, 1.0, 0.2)
    n_off = int((subsample(off, 10)["x"] > hm.bounds[1]).sum())
    assert geo["skipped"]["empty_runs"] == 1 and geo["skipped"]["pose_outside_map"] == n_off > 0
    assert len(samples) == 2 * 30 - n_off  # 3 s of each run at 10 Hz, minus the off-map poses
    assert geo["threshold_m"] == pytest.approx(0.28 * 0.66)
    # Traversable iff past the threshold and the window reaches no flip.
    far = samples["advancement"] > geo["threshold_m"]
    assert ((far & ~samples["failure"]) == (samples["label"] == 1)).all()
    assert (samples["failure"] & far).sum() > 0 and geo["failure_windows"] == 4
    assert geo["episodes"] == {"simulated": 3, "time": 1, "edge": 1, "flipped": 1}
    assert geo["cleaning"]["rows_in"] == 600 and geo["footprint"] == ROBOT
    # The stored patches are the cut of the stored poses, oriented by the heading.
    h = samples["heading"]
    again, flags = cut(hm, samples["x"], samples["y"], h, geometry(ROBOT, CAL, 0.02))
    assert np.array_equal(again, patches) and np.array_equal(flags, samples["outside_fraction"])
    assert not np.allclose(samples["yaw"], h)


@pytest.mark.parametrize("fraction", [0.1, 0.0])
def test_run_drops_patches_too_far_off_the_map(tmp_path, fraction):
    _, runs = make_inputs(tmp_path)
    cfg = {**CFG, "patches": {**CFG["patches"], "max_outside_fraction": fraction}}
    info = run(
        cfg,
        str(tmp_path / "m.npy"),
        [str(r) for r in runs[:2]],
        str(tmp_path / "calibration.json"),
        str(tmp_path / "out"),
    )
    _, samples = load(tmp_path / "out")
    assert info["skipped"]["patch_off_map"] > 0 and len(samples) > 0
    assert (samples["outside_fraction"] <= fraction).all()
    if fraction == 0:  # the default: no patch holds a pixel off the map, so no fill value
        assert info["with_outside_pixels"] == 0


def test_run_bad_inputs_fail_clearly(tmp_path):
    _, runs = make_inputs(tmp_path)
    args = (str(tmp_path / "calibration.json"), str(tmp_path / "out"))
    with pytest.raises(FileNotFoundError, match="heightmap"):
        run(CFG, str(tmp_path / "missing.npy"), [str(runs[0])], *args)
    with pytest.raises(ValueError, match="no clean poses"):
        run(CFG, str(tmp_path / "m.npy"), [str(runs[2])], *args)
    with pytest.raises(FileNotFoundError, match="advancement table"):
        run(
            CFG,
            str(tmp_path / "m.npy"),
            [str(tmp_path / "nope.parquet")],
            *args,
        )
    assert not (tmp_path / "out").exists()
