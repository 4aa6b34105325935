"""The oracle stage: repeats of test poses in the simulator (data.oracle) and the
network against their leave-one-out ceiling (learn.ceiling)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from krocktrav import config
from krocktrav.data.oracle import repeat_poses, sample_poses
from krocktrav.learn.ceiling import loo_scores, repeatability, score
from krocktrav.world.heightmap import Heightmap


def _arrays(labels, p, campaign=None) -> dict:
    labels = np.asarray(labels, np.float64)
    n = len(labels)
    return {
        "map": "m",
        "labels": labels,
        "campaign": np.asarray(campaign if campaign is not None else labels[:, 0], float),
        "runs": np.array([f"m/0/{i // 2}" for i in range(n)]),  # two poses per run
        "p": np.asarray(p, np.float64),
    }


def test_leave_one_out_oracle_and_repeatability():
    labels = np.array([[1, 1, 0], [0, 0, 0], [1, 1, 1]], float)
    assert loo_scores(labels).tolist() == [[0.5, 0.5, 1.0], [0, 0, 0], [1, 1, 1]]
    # Pairs that agree: pose 0 has 1 of 3, poses 1 and 2 all 3.
    assert repeatability(labels) == pytest.approx((1 / 3 + 1 + 1) / 3)


def test_repeatable_labels_put_the_oracle_at_one_and_a_wrong_network_below():
    rng = np.random.default_rng(0)
    truth = np.tile([0, 1], 20)
    labels = np.repeat(truth[:, None], 4, axis=1)  # every repeat the same
    wrong = np.where(rng.random(40) < 0.3, 1 - truth, truth) * 0.8 + 0.1
    out = score(_arrays(labels, wrong), n_boot=200)
    assert out["repeatability"] == 1.0 and out["oracle_auc"] == 1.0
    assert out["network_auc"] < 0.85 and out["gap"] == pytest.approx(1 - out["network_auc"])
    assert out["gap_lo"] > 0  # paired over the same resamples
    assert out["campaign_agreement"] == 1.0 and out["oracle_campaign_auc"] == 1.0


def test_coin_flip_labels_leave_no_ceiling():
    rng = np.random.default_rng(1)
    labels = (rng.random((400, 5)) < 0.5).astype(float)
    out = score(_arrays(labels, rng.random(400)), n_boot=100)
    assert abs(out["oracle_auc"] - 0.5) < 0.05 and abs(out["repeatability"] - 0.5) < 0.05
    assert out["oracle_auc_lo"] < 0.5 < out["oracle_auc_hi"]


def test_one_label_everywhere_is_said_not_scored():
    out = score(_arrays(np.ones((6, 3)), np.full(6, 0.9)), n_boot=50)
    assert out["single_class"] and "oracle_auc" not in out


def _test_set(labels) -> pd.DataFrame:
    n = len(labels)
    return pd.DataFrame(
        {
            "index": np.arange(n),
            "seed": 0,
            "episode": np.arange(n) // 3,
            "t": 2.0,
            "x": 0.0,
            "y": 0.0,
            "heading": 0.0,
            "label": labels,
        }
    )


def test_the_sample_takes_half_of_each_label_where_it_can():
    test = _test_set([1] * 90 + [0] * 10)
    a = sample_poses(test, 16, np.random.default_rng(0))
    assert len(a) == 16 and a["label"].sum() == 8 and a["index"].is_unique
    b = sample_poses(test, 30, np.random.default_rng(0))
    assert (b["label"] == 0).sum() == 10 and len(b) == 30  # every negative, then positives
    assert sample_poses(test, 500, np.random.default_rng(0)).shape[0] == 100
    again = sample_poses(test, 16, np.random.default_rng(0))
    assert again["index"].tolist() == a["index"].tolist()


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """A real campaign job: 3 episodes of 4 s on a bumpy 5 x 4 m map, logged to MCAP."""
    from conftest import ROOT
    from krocktrav.data.poses import read_mcap
    from krocktrav.sim.simulate import run_job

    rng = np.random.default_rng(3)
    h = np.cumsum(rng.normal(0, 0.004, (201, 251)), axis=1).astype(np.float32)
    path = tmp_path_factory.mktemp("map") / "bumpy.npy"
    Heightmap(h, 0.02, (-1.0, 0.5)).save(path)
    cfg = config.validate(
        {
            "maps": {"train": ["x"], "test": ["y"]},
            "simulation": {"episodes_per_job": 3, "episode_s": 4.0, "spawn_margin_m": 0.44},
            "advancement": {"window_s": 1.0},
            "oracle": {"poses_per_map": 4, "repeats": 3},
        }
    )
    cfg["robot"]["urdf"] = str(ROOT / "robots/krock/krock.urdf")
    out = tmp_path_factory.mktemp("sim") / "a.mcap"
    run_job(cfg, "bumpy", str(path), 0, str(out))
    df, _ = read_mcap(out)
    return cfg, Heightmap.load(path, nodata=True), df


def test_walking_repeats_replay_the_campaign_to_the_bit(campaign):
    """The walking protocol replays the logged job: at every sampled pose the replayed robot
    stands where the log says, to the bit; its unjittered branch walks the logged window
    to within a few centimetres; the jittered repeats differ from it and from each other."""
    cfg, hm, df = campaign
    logged = df.set_index(["episode", "t"])
    rows = df[df["t"].round(6).isin([2.0, 2.5]) & (df["episode"] < 3)].reset_index(drop=True)
    later = logged.loc[list(zip(rows["episode"], (rows["t"] + 1.0).round(6), strict=True))]
    adv = (later["x"].to_numpy() - rows["x"]) * np.cos(rows["yaw"]) + (
        later["y"].to_numpy() - rows["y"]
    ) * np.sin(rows["yaw"])
    test = rows.assign(index=np.arange(len(rows)), seed=0, heading=rows["yaw"], label=0)
    test.loc[::2, "label"] = 1  # both labels for the sample (the values are not used here)
    table = repeat_poses(cfg, "bumpy", hm, test, threshold_m=0.1)
    assert len(table) == 4 * 3 and (table["replay_error_m"] == 0.0).all()
    first = table.groupby("index").first()
    # Not to the bit: a restored state lacks the solver's warm start (1-2 cm here).
    np.testing.assert_allclose(first["replay_advancement"], adv.loc[first.index], atol=0.03)
    spread = table.groupby("index")["advancement"].agg(["min", "max"])
    assert (spread["max"] - spread["min"] > 1e-4).all()  # jitter and phase change the walk
    shift = table["phase_strides"].abs()
    assert (shift <= cfg["oracle"]["phase_strides"]).all() and shift.max() > 0


def test_a_replay_that_misses_the_logged_pose_is_refused(campaign):
    """A test set from another campaign (here: a pose whose episode ended before its t)
    cannot be replayed: a clear error instead of labels of some other walk."""
    from krocktrav.errors import DataError

    cfg, hm, df = campaign
    test = _test_set([1]).assign(t=60.0, episode=1)
    with pytest.raises(DataError, match="episode 1 ended before t = 60.0 s"):
        repeat_poses(cfg, "bumpy", hm, test, threshold_m=0.1)


def test_dropped_repeats_in_pybullet_see_the_wall():
    """Krock dropped before a 40 cm wall does not advance whatever the jitter and gait
    phase; on open ground it does, every time; the same seed repeats every number."""
    h = np.zeros((51, 201), np.float32)  # 4 x 1 m, wall across x = 2.0..2.08 m
    h[:, 100:105] = 0.4
    hm = Heightmap(h, 0.02, (0.0, 0.0))
    poses = _test_set([1, 0, 1, 0]).assign(
        x=[0.5, 1.5, 3.5, 2.6], y=0.5, heading=[0.0, 0.0, math.pi, math.pi]
    )
    cfg = config.validate(
        {
            "maps": {"train": ["a"], "test": ["b"]},
            "oracle": {"poses_per_map": 4, "repeats": 2, "protocol": "dropped"},
        }
    )
    table = repeat_poses(cfg, "wall", hm, poses, threshold_m=0.2)
    assert len(table) == 8 and set(table["repeat"]) == {0, 1}
    by_pose = table.groupby("index")["label"].agg(["min", "max"])
    assert by_pose["min"].tolist() == [1, 0, 1, 0] and by_pose["max"].tolist() == [1, 0, 1, 0]
    assert (table["dx"].abs() <= 0.02).all() and (table["dyaw"].abs() <= math.radians(3)).all()
    assert table["phase_strides"].nunique() == 8  # a gait phase per repeat
    again = repeat_poses(cfg, "wall", hm, poses, threshold_m=0.2)
    pd.testing.assert_frame_equal(table, again)
