"""krocktrav.data.footprint rebuilds the body from a real MCAP's logged pose and joints: its
link boxes must be those the simulation itself had at every state; its study job (footprint
.json) takes them from the pose and advancement tables as the workflow writes them."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from krocktrav.config import validate
from krocktrav.data import footprint as ft
from krocktrav.data.poses import mcap_to_parquet, read_mcap
from krocktrav.errors import DataError
from krocktrav.sim.runlog import RunLog
from krocktrav.sim.session import open_session
from krocktrav.sim.simulate import start_episode, step_episode
from krocktrav.world.heightmap import Heightmap

URDF = str(ROOT / "robots/krock/krock.urdf")
# Spawns (x, y, yaw): one along world x, one along world y, so that a patch frame turned
# by the heading is tested too (world boxes only line up with it at multiples of 90 deg).
SPAWNS = [(-1.2, 0.0, 0.0), (0.0, -1.2, math.pi / 2)]
EPISODE_S = 4.0


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    """A real flat-map run logged by the package's RunLog, and the link boxes PyBullet had
    at every logged state (in world x, y, relative to the logged pose)."""
    cfg = validate({"maps": {"train": ["x"], "test": ["y"]}})
    sim = cfg["simulation"]
    hm = Heightmap(np.zeros((201, 201), np.float32), 0.02, (-2.0, -2.0))
    session = open_session(hm, {"urdf": URDF, "gait": "normal"}, tiles=False)
    k, c = session.krock, session.client
    path = tmp_path_factory.mktemp("log") / "flat.mcap"
    log, live = RunLog(path), []
    n = int(round(EPISODE_S * sim["pose_rate_hz"]))
    ns = int(round(1e9 / sim["pose_rate_hz"]))
    episodes = []
    for ep, (x, y, yaw) in enumerate(SPAWNS):
        start_episode(k, hm, sim, x, y, yaw)
        start_ns = ep * (n + 1) * ns
        for i in range(n + 1):
            if i:
                step_episode(k, i, sim)
            pos, _, _ = log.state(k, ep, i / sim["pose_rate_hz"], start_ns + i * ns)
            b = np.array([c.getAABB(k.body, j)[:2] for j in range(-1, c.getNumJoints(k.body))])
            live.append((ep, i / sim["pose_rate_hz"], b[:, :, :2] - np.array(pos[:2])))
        episodes.append({"episode": ep, "start_ns": start_ns, "end_s": EPISODE_S})
    log.meta("job", {"map": "flat", "seed": 0})
    log.meta("robot", session.robot_meta())
    log.meta("episodes", episodes)
    log.close()
    session.close()
    return path, live


def test_body_rebuilt_from_the_log_matches_the_simulation(walked):
    path, live = walked
    df, meta = read_mcap(path)
    t0, window = 2.5, 1.5  # after the settle (1 s) and the one-stride ramp-in
    rows = df[np.isclose(df["t"], t0)]
    samples = pd.DataFrame(
        {
            "episode": rows["episode"].to_numpy(),
            "t": rows["t"].to_numpy(),
            "x": rows["x"].to_numpy(),
            "y": rows["y"].to_numpy(),
            "heading": [s[2] for s in SPAWNS],  # the spawn yaw the controller holds
        }
    )
    m = ft.measure(df, meta["robot"]["joint_names"], samples, window, every_s=0.02, urdf=URDF)
    for i, (_, _, yaw) in enumerate(SPAWNS):
        # The live boxes of the window, in the same patch frame (u ahead, v left).
        s0 = samples.iloc[i]
        off = np.array([s0["x"], s0["y"]])
        got = []
        for ep, t, b in live:
            if ep == i and t0 - 1e-9 <= t <= t0 + window + 1e-9:
                p = np.array(df[(df["episode"] == ep) & np.isclose(df["t"], t)][["x", "y"]])[0]
                w = b + (p - off)  # relative to the pose at t0
                if yaw == 0.0:
                    u_lo, u_hi, v = w[:, 0, 0].min(), w[:, 1, 0].max(), np.abs(w[:, :, 1]).max()
                else:  # heading +90 deg: u = world y, v = -world x
                    u_lo, u_hi, v = w[:, 0, 1].min(), w[:, 1, 1].max(), np.abs(w[:, :, 0]).max()
                got.append((-u_lo, u_hi, v))
        got = np.array(got)
        r = m.iloc[i]
        assert r["states"] == len(got) == round(window * 50) + 1
        # To 5 mm: the logged body-axis yaw takes the hind girdle's position from the
        # previous physics step (getLinkState without forward kinematics), up to 0.4 deg
        # off, 3 mm at the hind feet; the girdle's own swing (+-17 deg) is what a wrong
        # rebuild would miss, centimetres.
        at_t0 = [r["behind_t0_m"], r["ahead_t0_m"], r["side_t0_m"]]
        np.testing.assert_allclose(got[0], at_t0, atol=5e-3)
        over = [r["behind_m"], r["ahead_m"], r["side_m"]]
        np.testing.assert_allclose(got.max(axis=0), over, atol=5e-3)
        # On flat ground the body reaches about as far back as the calibrated footprint
        # (0.50 m, docs/patches.md), and ahead by what the pose advanced.
        assert 0.45 < r["behind_m"] < 0.53, r["behind_m"]
        assert r["advance_m"] > 0.2, r["advance_m"]
        assert r["ahead_m"] - r["ahead_t0_m"] == pytest.approx(r["advance_m"], abs=0.05)


def test_study_job_measures_the_tables_the_workflow_writes(walked, tmp_path):
    """footprint.run on the run's pose table and an advancement-like table of its windows:
    the quantile 1 reach is the largest measured, the same as measuring directly; an
    advancement table without its pose table is named."""
    path, _ = walked
    poses = tmp_path / "poses" / "flat" / "seed0.parquet"
    poses.parent.mkdir(parents=True)
    mcap_to_parquet(str(path), str(poses))
    df, meta = read_mcap(path)
    rows = df[np.isclose(df["t"], 2.5) | np.isclose(df["t"], 2.0)]
    adv = pd.DataFrame(
        {
            "map": "flat",
            "seed": 0,
            "episode": rows["episode"].to_numpy(),
            "t": rows["t"].to_numpy(),
            "x": rows["x"].to_numpy(),
            "y": rows["y"].to_numpy(),
            "heading": [SPAWNS[e][2] for e in rows["episode"]],
            "failure": False,
        }
    )
    table = tmp_path / "advancement" / "flat" / "seed0.parquet"
    table.parent.mkdir(parents=True)
    adv.to_parquet(table)
    cfg = validate(
        {
            "maps": {"train": ["x"], "test": ["y"]},
            "robot": {"urdf": URDF},
            "advancement": {"window_s": 1.5},
            "footprint": {"quantile": 1.0, "samples_per_map": 100, "every_s": 0.1},
        }
    )
    out = tmp_path / "footprint.json"
    info = ft.run(cfg, [str(poses)], [str(table)], str(out))
    assert json.loads(out.read_text()) == info
    assert info["samples"] == len(adv) == 4 and info["maps"]["flat"]["samples"] == 4
    direct = ft.measure(df, meta["robot"]["joint_names"], adv, 1.5, 0.1, URDF)
    for k in ft.REACH:
        assert info[f"{k}_m"] == pytest.approx(direct[f"{k}_m"].max())
    assert 0.45 < info["behind_m"] < 0.6 and info["ahead_m"] > 0.3
    with pytest.raises(DataError, match="other/seed0.parquet"):
        ft.run(cfg, [str(poses)], [str(tmp_path / "advancement/other/seed0.parquet")], str(out))
    off = ft.run({**cfg, "footprint": {**cfg["footprint"], "quantile": None}}, [], [], str(out))
    assert off["quantile"] is None and "behind_m" not in off
