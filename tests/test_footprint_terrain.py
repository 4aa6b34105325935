"""benchmarks/footprint_terrain.py rebuilds the body from a real MCAP's logged pose and joints:
its link boxes must be those the simulation itself had at every state."""

from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from krocktrav.config import validate
from krocktrav.data.poses import read_mcap
from krocktrav.sim.runlog import RunLog
from krocktrav.sim.session import open_session
from krocktrav.sim.simulate import start_episode, step_episode
from krocktrav.world.heightmap import Heightmap

_spec = importlib.util.spec_from_file_location(
    "footprint_terrain", ROOT / "benchmarks/footprint_terrain.py"
)
ft = importlib.util.module_from_spec(_spec)
sys.modules["footprint_terrain"] = ft
_spec.loader.exec_module(ft)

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
