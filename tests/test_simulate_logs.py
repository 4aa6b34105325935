"""Real PyBullet episodes to a real MCAP, and back to Parquet."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import LOG_COLUMNS, ROOT
from krocktrav.config import validate
from krocktrav.data.poses import LogError, mcap_to_parquet, read_mcap
from krocktrav.errors import KrockError
from krocktrav.sim.simulate import job_rng, run_job, spawn_poses
from krocktrav.world.heightmap import Heightmap


@pytest.fixture(scope="module")
def bumpy(tmp_path_factory):
    rng = np.random.default_rng(3)
    h = np.cumsum(rng.normal(0, 0.002, (201, 251)), axis=1).astype(np.float32) + 0.3
    path = tmp_path_factory.mktemp("map") / "bumpy.npy"
    Heightmap(h, 0.02, (-1.0, 0.5)).save(path)
    return path


@pytest.fixture(scope="module")
def cfg():
    c = validate(
        {
            "maps": {"train": ["x"], "test": ["y"]},
            # The 4 x 5 m map is small: spawns 0.44 m from the edge, not the default 1.2 m.
            "simulation": {"episodes_per_job": 2, "episode_s": 3.0, "spawn_margin_m": 0.44},
            "advancement": {"window_s": 1.0},
        }
    )
    c["robot"]["urdf"] = str(ROOT / "robots/krock/krock.urdf")
    return c


@pytest.fixture(scope="module")
def job(bumpy, cfg, tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "a.mcap"
    run_job(cfg, "bumpy", str(bumpy), 7, str(out))
    return out


def test_same_seed_same_bytes_other_seed_other_spawns(job, bumpy, cfg, tmp_path):
    again = tmp_path / "b.mcap"
    run_job(cfg, "bumpy", str(bumpy), 7, str(again))
    assert again.read_bytes() == job.read_bytes()
    other = tmp_path / "c.mcap"
    run_job(cfg, "bumpy", str(bumpy), 8, str(other))
    _, m1 = read_mcap(job)
    _, m2 = read_mcap(other)
    assert m1["episodes"][0]["x"] != m2["episodes"][0]["x"]


def test_poses_at_50hz_of_simulated_time(job, cfg):
    df, meta = read_mcap(job)
    assert sorted(df["episode"].unique()) == [0, 1]
    for _, ep in df.groupby("episode"):
        assert np.allclose(np.diff(ep["t"]), 1 / 50)
        assert ep["t"].iloc[0] == 0.0 and ep["t"].iloc[-1] <= 3.0 + 1e-9
    assert meta["physics"] and meta["robot"]["joint_names"]
    assert meta["job"]["code_version"]
    # The robot walks: an episode ends ahead of where it started the walk (on this rough
    # random-walk ground, by 0.2 m in 2 s at least in one of the two episodes).
    ahead = []
    for _, ep in df.groupby("episode"):
        start, end = ep[ep["t"] >= 1.0].iloc[0], ep.iloc[-1]
        yaw = start["yaw"]
        ahead.append((end["x"] - start["x"]) * np.cos(yaw) + (end["y"] - start["y"]) * np.sin(yaw))
    assert max(ahead) > 0.2, ahead


def test_parquet_typed_columns(job, tmp_path):
    df = mcap_to_parquet(str(job), str(tmp_path / "a.parquet"))
    import pandas as pd

    back = pd.read_parquet(tmp_path / "a.parquet")
    assert list(back.columns[: len(LOG_COLUMNS)]) == LOG_COLUMNS
    assert back["episode"].dtype == np.int32 and back["x"].dtype == np.float64
    joint_cols = [c for c in back.columns if c.startswith("q_")]
    assert joint_cols and back[joint_cols[0]].dtype == np.float32
    assert len(back) == len(df)
    assert set(back["end_reason"]) <= {"time", "edge"}  # 3 s walks on gentle bumps
    # Same MCAP, same Parquet bytes.
    mcap_to_parquet(str(job), str(tmp_path / "b.parquet"))
    assert (tmp_path / "a.parquet").read_bytes() == (tmp_path / "b.parquet").read_bytes()


def test_truncated_and_corrupt_mcap_name_the_file(job, tmp_path):
    data = job.read_bytes()
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogError, match="truncated.mcap"):
        mcap_to_parquet(str(truncated), str(tmp_path / "t.parquet"))
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap at all" * 100)
    with pytest.raises(LogError, match="garbage.mcap"):
        mcap_to_parquet(str(garbage), str(tmp_path / "g.parquet"))
    assert not (tmp_path / "t.parquet").exists() and not (tmp_path / "g.parquet").exists()


def test_truncated_mcap_through_the_cli_is_one_line_without_traceback(job, tmp_path):
    """What the poses rule runs: the message names the file, and no traceback comes first."""
    import subprocess
    import sys
    from pathlib import Path

    truncated = tmp_path / "seed0.mcap"
    truncated.write_bytes(job.read_bytes()[:-4096])  # cut mid-file, as a killed writer
    krocktrav = str(Path(sys.executable).parent / "krocktrav")
    res = subprocess.run(
        [krocktrav, "poses", "--mcap", str(truncated), "--out", str(tmp_path / "p.parquet")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode != 0
    assert "Traceback" not in res.stderr, res.stderr
    (line,) = [ln for ln in res.stderr.splitlines() if "error" in ln]
    assert f"{truncated}: not a readable MCAP file" in line, res.stderr
    assert not (tmp_path / "p.parquet").exists()


def test_tilt_ends_the_episode_and_the_pose_table_says_why(bumpy, cfg, tmp_path):
    """An episode ends as flipped once the body's up axis tilts past max_tilt_rad (here a
    tiny one, so it fires on the bumps); the pose table carries each episode's end."""
    tight = {**cfg, "simulation": {**cfg["simulation"], "max_tilt_rad": 0.02}}
    out = tmp_path / "tilted.mcap"
    run_job(tight, "bumpy", str(bumpy), 7, str(out))
    df = mcap_to_parquet(str(out), str(tmp_path / "tilted.parquet")).to_pandas()
    _, meta = read_mcap(out)
    from krocktrav.data.advancement import tilt

    for e in meta["episodes"]:
        rows = df[df["episode"] == e["episode"]]
        assert e["end_reason"] == "flipped" and rows["t"].max() == pytest.approx(e["end_s"])
        tilts = tilt(rows)
        assert tilts[-1] > 0.02 and (tilts[:-1] <= 0.02).all()
        assert (rows["end_reason"] == "flipped").all() and (rows["end_s"] == e["end_s"]).all()


def test_spawns_keep_the_margin_and_yaw_is_independent_of_position():
    hm = Heightmap(np.zeros((251, 401), np.float32), 0.02, (3.0, -1.0))
    poses = spawn_poses(job_rng("m", 0), hm, 4000, 0.44)
    x, y, yaw = poses.T
    xmin, xmax, ymin, ymax = hm.bounds
    assert (x >= xmin + 0.44).all() and (x <= xmax - 0.44).all()
    assert (y >= ymin + 0.44).all() and (y <= ymax - 0.44).all()
    assert abs(np.corrcoef(y, yaw)[0, 1]) < 0.05 and abs(np.corrcoef(x, yaw)[0, 1]) < 0.05
    assert yaw.min() < -3.0 and yaw.max() > 3.0


def test_flat_spawns_keep_the_whole_body_off_obstacles():
    h = np.zeros((200, 300), np.float32)
    h[:, :150] = np.random.default_rng(0).uniform(0, 0.2, (200, 150))  # rough left half
    hm = Heightmap(h, 0.02, (0.0, 0.0))
    box = (0.5, 0.1, 0.2)  # long behind the pose, short ahead: the check must turn with yaw
    poses = spawn_poses(job_rng("m", 1), hm, 200, 0.44, "flat", body_box_m=box)
    x, y, yaw = poses.T
    # The body rectangle's corners, turned to each yaw, all lie on the flat right half.
    for u, v in [(-0.5, -0.2), (-0.5, 0.2), (0.1, -0.2), (0.1, 0.2)]:
        assert (x + np.cos(yaw) * u - np.sin(yaw) * v > 3.0 - 0.02).all()
    # Poses facing the rough half (hind end on the flat side) come closer to it than poses
    # facing away: a disc around the pose could not tell them apart.
    facing = np.cos(yaw) < -0.9
    away = np.cos(yaw) > 0.9
    assert facing.sum() > 10 and away.sum() > 10
    assert x[facing].min() < 3.3 < x[away].min()
    assert np.array_equal(
        poses, spawn_poses(job_rng("m", 1), hm, 200, 0.44, "flat", body_box_m=box)
    )
    rough = Heightmap(np.random.default_rng(0).uniform(0, 0.2, (200, 300)).astype(np.float32), 0.02)
    with pytest.raises(KrockError, match="finds 0 of 5 poses .* under the body"):
        spawn_poses(job_rng("m", 1), rough, 5, 0.44, "flat", body_box_m=box)


def test_the_map_spawn_strategy_overrides_the_config(cfg, tmp_path):
    rng = np.random.default_rng(0)
    h = np.zeros((151, 201), np.float32)
    h[:, :100] = rng.uniform(0, 0.15, (151, 100))  # holes-like rough half, x < 2 m
    flat_half = tmp_path / "half.npy"
    Heightmap(h, 0.02, (0.0, 0.0), meta={"spec": "maps/half.yaml"}).save(flat_half)
    one = {**cfg, "simulation": {**cfg["simulation"], "episodes_per_job": 3, "episode_s": 1.0}}
    run_job(one, "half", str(flat_half), 0, str(tmp_path / "a.mcap"), spawn="flat")
    _, meta = read_mcap(tmp_path / "a.mcap")
    assert meta["job"]["spawn"] == "flat" and cfg["simulation"]["spawn"] == "random"
    assert all(e["x"] > 2.0 + 0.2 for e in meta["episodes"])
    margin = meta["job"]["spawn_margin_m"]
    assert margin == one["simulation"]["spawn_margin_m"]
    assert all(min(e["x"], 4 - e["x"], e["y"], 3 - e["y"]) >= margin for e in meta["episodes"])
    # No flat ground at all: the first job stops, naming the spec and the way out.
    Heightmap(rng.uniform(0, 0.15, (151, 201)), 0.02, meta={"spec": "maps/holes.yaml"}).save(
        tmp_path / "rough.npy"
    )
    with pytest.raises(KrockError, match=r"holes.yaml: spawn 'flat' finds 0 of 3 .*body.*random"):
        run_job(one, "rough", str(tmp_path / "rough.npy"), 0, str(tmp_path / "b.mcap"), "flat")
    assert not (tmp_path / "b.mcap").exists()
