"""Cleaning and advancement on trajectories whose answer is known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from krocktrav.data.advancement import advancement, clean, heading
from krocktrav.data.poses import _euler
from krocktrav.sim.robot import tilt

CLEANING = {"drop_first_s": 1.0, "max_tilt_rad": 2.0, "edge_margin_m": 0.44}
DROPS = ("settle", "ramp_in", "flipped", "edge", "window_past_end")


def straight(speed=0.3, yaw=0.4, seconds=6.0, rate=50.0, episode=0, x0=2.0, y0=2.0):
    t = np.arange(int(seconds * rate) + 1) / rate
    return pd.DataFrame(
        {
            "map": "m",
            "seed": 0,
            "episode": episode,
            "t": t,
            "x": x0 + speed * t * np.cos(yaw),
            "y": y0 + speed * t * np.sin(yaw),
            "z": 0.2,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": yaw,
        }
    )


def test_forward_and_backward_advancement_is_signed():
    fwd = straight(speed=0.3)
    back = straight(speed=-0.2, episode=1)
    df = pd.concat([fwd, back], ignore_index=True)
    adv = advancement(df, window_s=2.0)
    a0 = adv[df["episode"] == 0]
    a1 = adv[df["episode"] == 1]
    assert np.nanmax(np.abs(a0 - 0.6)) < 1e-9
    assert np.nanmax(np.abs(a1 + 0.4)) < 1e-9
    # The last 2 s of each episode have no future pose: NaN, never the next episode's.
    assert np.isnan(a0[-100:]).all() and np.isfinite(a0[:-100]).all()


def test_window_is_simulated_seconds_not_rows():
    """At 25 Hz a 2 s window is 50 rows, at 50 Hz 100 rows: same advancement."""
    a50 = advancement(straight(rate=50.0), 2.0)
    a25 = advancement(straight(rate=25.0), 2.0)
    assert np.nanmean(a50) == pytest.approx(0.6) and np.nanmean(a25) == pytest.approx(0.6)


def test_projection_on_heading_at_t():
    df = straight(speed=0.3, yaw=0.0)
    df["yaw"] = np.pi / 2  # walking sideways: no advancement along the heading
    assert np.nanmax(np.abs(advancement(df, 1.0))) < 1e-9


def test_unsorted_rows_and_missing_samples():
    df = straight().sample(frac=1.0, random_state=1)
    adv = advancement(df, 2.0)
    ok = np.isfinite(adv)
    assert np.allclose(adv[ok], 0.6)
    gap = straight().drop(index=range(200, 210)).reset_index(drop=True)  # t = 4.00..4.18 s
    adv = advancement(gap, 2.0)
    t = np.round(gap["t"].to_numpy() * 50).astype(int)
    future = t + 100
    has_future = (future <= 300) & ~((future >= 200) & (future < 210))
    # A hole in the log gives NaN, never a pose from another time.
    assert np.array_equal(np.isnan(adv), ~has_future)


def test_clean_counts_every_drop_by_reason():
    df = straight(speed=0.5, yaw=0.0, seconds=10.0, x0=1.0)  # reaches the edge at x = 5.56
    bounds = (0.0, 6.0, 0.0, 4.0)
    other = straight(speed=0.5, yaw=0.0, seconds=4.0, x0=1.0, episode=1)
    both = pd.concat([df, other], ignore_index=True)
    out, per_episode = clean(both, bounds, CLEANING, 2.0, steady_start_s=2.0)
    assert per_episode["episode"].tolist() == [0, 1]
    assert per_episode["rows_in"].tolist() == [len(df), len(other)]
    second = per_episode.iloc[1]
    # Settle t < 1 s (50 rows), ramp-in 1 <= t < 2 s (50 rows), no flip, no edge.
    assert (second["settle"], second["ramp_in"], second["flipped"], second["edge"]) == (
        50,
        50,
        0,
        0,
    )
    assert second["window_past_end"] == 100 and second["rows_out"] == len(other) - 200
    assert second["failure_window"] == 0
    drops = per_episode.iloc[0]
    assert drops["rows_in"] == len(df)
    # From the first pose within 0.44 m of x = 6 (x >= 5.56 at t >= 9.12 s) to the end.
    assert drops["edge"] == int((df["x"] > 6.0 - 0.44).sum())
    assert sum(drops[k] for k in DROPS) + drops["rows_out"] == drops["rows_in"]
    out = out[out["episode"] == 0]
    assert (out["t"] >= 2.0).all() and (out["x"] < 5.56).all()
    assert np.isfinite(out["advancement"]).all() and not out["failure"].any()


def flipped_episode(end_s: float = 6.0, reason: str = "flipped", tip: float = 2.2):
    """A run the simulator ended at `end_s`; its last pose tipped backward by `tip` rad."""
    df = straight(speed=0.3, yaw=0.0, seconds=end_s)
    df["end_reason"] = pd.Categorical([reason] * len(df), categories=["time", "edge", "flipped"])
    df["end_s"] = end_s
    # Backward, as ZYX Euler angles show it (roll pi, pitch pi - 2.2, yaw + pi): a test
    # on |pitch| > 2 never sees it.
    q = np.array([0.0, np.sin(tip / 2), 0.0, np.cos(tip / 2)])
    roll, pitch, yaw = (float(v[0]) for v in _euler(q[None]))
    df.loc[df.index[-1], ["roll", "pitch", "yaw"]] = roll, pitch, yaw
    return df


def test_windows_reaching_a_flip_are_kept_as_failures():
    df = flipped_episode()
    bounds = (0.0, 10.0, 0.0, 10.0)
    out, per_episode = clean(df, bounds, CLEANING, 2.0, steady_start_s=1.5)
    e = per_episode.iloc[0]
    assert e["end_reason"] == "flipped" and e["flipped"] == 1  # the flipped pose itself
    # Windows from t >= 4 s (t + 2 s reaches the flip at 6 s) are failures, kept.
    fail = out[out["failure"]]
    assert np.allclose(fail["t"], np.arange(200, 300) / 50)
    assert e["failure_window"] == len(fail) == 100 and e["window_past_end"] == 0
    # Their advancement is the way up to the flip: walking on, yet labelled a failure.
    assert np.allclose(fail["advancement"], 0.3 * (6.0 - fail["t"]), atol=1e-9)
    assert (out.loc[~out["failure"], "t"] < 4.0 - 1e-9).all()
    # The simulator's end reason counts even when the last pose is tilted less than the
    # cleaning threshold (the two thresholds are separate keys).
    ended, per_ep = clean(flipped_episode(tip=0.3), bounds, CLEANING, 2.0, 1.5)
    assert ended["failure"].sum() == 100 and per_ep.iloc[0]["flipped"] == 1
    # The same run censored at the map edge instead: those windows are dropped, not kept.
    censored, per_ep = clean(flipped_episode(reason="edge", tip=0.3), bounds, CLEANING, 2.0)
    assert not censored["failure"].any() and per_ep.iloc[0]["window_past_end"] == 100


def test_tilt_fires_for_pitch_and_roll():
    for axis in (0, 1):  # a tip-over to the side (roll) and backward (pitch)
        for angle in (0.5, 1.4, 2.2, 3.0):
            q = np.zeros(4)
            q[axis], q[3] = np.sin(angle / 2), np.cos(angle / 2)
            roll, pitch, _ = _euler(q[None])
            frame = pd.DataFrame({"roll": roll, "pitch": pitch})
            from krocktrav.data.advancement import tilt as tilt_euler

            assert tilt(q) == pytest.approx(angle) and tilt_euler(frame)[0] == pytest.approx(angle)
    # Yaw does not tilt.
    assert tilt([0.0, 0.0, np.sin(1.0), np.cos(1.0)]) == pytest.approx(0.0)


def test_heading_is_the_stride_mean_of_the_body_axis_and_uses_no_future_pose():
    df = straight(speed=0.3, yaw=0.3, seconds=6.0)
    t = df["t"].to_numpy()
    # The body axis swings +-10 deg at the stride frequency, as with the gait.
    df["yaw"] = 0.3 + np.radians(10) * np.sin(2 * np.pi * 0.8 * t)
    h = heading(df, 1.25)
    full = t >= 1.25
    assert np.abs(h[full] - 0.3).max() < 2e-3  # one stride averages the swing away
    assert np.abs(df["yaw"].to_numpy()[full] - 0.3).max() > 0.17
    # Changing poses after t = 3 s changes nothing at or before it.
    later = df.copy()
    later.loc[later["t"] > 3.0, "yaw"] = -2.0
    h2 = heading(later, 1.25)
    assert np.array_equal(h2[t <= 3.0], h[t <= 3.0]) and not np.allclose(h2, h)
    # The first pose has no past: its own yaw.
    assert h[0] == df["yaw"].iloc[0]


def test_drops_table_per_run(tmp_path):
    import json

    from krocktrav.data.advancement import run, summarise_drops
    from krocktrav.world.heightmap import Heightmap

    hm = tmp_path / "m.npy"
    Heightmap(np.zeros((201, 301), np.float32), 0.02, (0.0, 0.0)).save(hm)
    runs = [flipped_episode(), straight(episode=1, yaw=-1.0, speed=0.5)]
    df = pd.concat(runs, ignore_index=True)
    df["end_reason"] = df["end_reason"].fillna("edge")
    df["end_s"] = df["end_s"].fillna(6.0)
    df.to_parquet(tmp_path / "log.parquet")
    cal = tmp_path / "calibration.json"
    cal.write_text(
        json.dumps(
            {
                "window_s": 2.0,
                "mean_advancement_m": 0.6,
                "max_advancement_m": 0.7,
                "steady_start_s": 1.5,
                "heading_window_s": 1.25,
                "footprint": {},
            }
        )
    )
    cfg = {"cleaning": CLEANING, "advancement": {"window_s": 2.0}}
    paths = [str(tmp_path / f) for f in ("log.parquet", "m.npy", "calibration.json")]
    run(cfg, *paths, str(tmp_path / "a.parquet"), str(tmp_path / "a.drops.json"))
    drops = json.loads((tmp_path / "a.drops.json").read_text())
    assert drops["rows_in"] == len(df) and len(drops["episodes"]) == 2
    assert drops["steady_start_s"] == 1.5 and drops["failure_window"] == 100
    table = summarise_drops([str(tmp_path / "a.drops.json")], str(tmp_path / "drops.csv"))
    back = pd.read_csv(tmp_path / "drops.csv")
    assert len(back) == 2 and back["rows_in"].sum() == len(df)
    assert back["end_reason"].tolist() == ["flipped", "edge"]
    assert (back["rows_in"] == back[[*DROPS, "rows_out"]].sum(axis=1)).all()
    assert (back["failure_window"] <= back["rows_out"]).all()
    assert table["edge"].iloc[1] > 0  # yaw -1 walks towards y = 0 and reaches the margin
    kept = pd.read_parquet(tmp_path / "a.parquet")
    assert {"heading", "advancement", "failure"} <= set(kept.columns)
    assert kept["failure"].sum() == 100
    # A pose table without end reasons (an older poses rule) is refused by name.
    df.drop(columns=["end_reason", "end_s"]).to_parquet(tmp_path / "old.parquet")
    with pytest.raises(ValueError, match="old.parquet.*end_reason"):
        run(cfg, str(tmp_path / "old.parquet"), *paths[1:], str(tmp_path / "b.parquet"), "b.json")


@pytest.fixture(scope="module")
def flat_logs(tmp_path_factory):
    """Real flat-ground episodes (PyBullet -> MCAP -> Parquet), as the calibration map gives."""
    from conftest import ROOT
    from krocktrav.config import validate
    from krocktrav.data.poses import mcap_to_parquet
    from krocktrav.sim.simulate import run_job
    from krocktrav.world.heightmap import Heightmap

    d = tmp_path_factory.mktemp("flat")
    Heightmap(np.zeros((301, 301), np.float32), 0.02).save(d / "flat.npy")
    cfg = validate(
        {
            "maps": {"train": ["x"], "test": ["y"]},
            "simulation": {"episodes_per_job": 3, "episode_s": 7.0},
            "robot": {"urdf": str(ROOT / "robots/krock/krock.urdf")},
        }
    )
    run_job(cfg, "flat", str(d / "flat.npy"), 0, str(d / "flat.mcap"))
    mcap_to_parquet(str(d / "flat.mcap"), str(d / "flat.parquet"))
    return cfg, d


def test_calibration_measures_the_ramp_in_and_uses_steady_windows_only(flat_logs, tmp_path):
    from krocktrav.data.calibration import calibrate

    cfg, d = flat_logs
    cal = calibrate(cfg, [str(d / "flat.parquet")], str(d / "flat.npy"), str(tmp_path / "c.json"))
    stride = cal["heading_window_s"]
    assert stride == pytest.approx(1.25) and cal["footprint"]["behind_m"] > 0.45
    walk = cfg["cleaning"]["drop_first_s"]
    # The stride and spine ramp in over one stride; the speed settles a little later.
    assert walk + stride < cal["steady_start_s"] < walk + 2.5 * stride
    df = pd.read_parquet(d / "flat.parquet")
    df["heading"] = heading(df, stride)
    adv = advancement(df, 2.0, heading_col="heading")
    t = df["t"].to_numpy()
    ramp = np.nanmean(adv[(t >= 1.0) & (t < 1.5)])
    steady = np.nanmean(adv[t >= cal["steady_start_s"]])
    assert ramp < 0.9 * steady  # windows in the ramp-in walk visibly less far
    assert cal["mean_advancement_m"] == pytest.approx(steady, rel=1e-6)
    assert cal["windows"]["2"]["samples"] == int(np.isfinite(adv[t >= cal["steady_start_s"]]).sum())
