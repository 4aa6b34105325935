"""Cleaning and advancement on trajectories whose answer is known."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from krocktrav.data.advancement import advancement, clean

CLEANING = {"drop_first_s": 1.0, "max_tilt_rad": 2.0, "edge_margin_m": 0.44}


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
    df.loc[(df["t"] > 3.0) & (df["t"] < 3.5), "roll"] = 2.5  # flipped for 0.5 s
    bounds = (0.0, 6.0, 0.0, 4.0)
    other = straight(speed=0.5, yaw=0.0, seconds=4.0, x0=1.0, episode=1)
    out, per_episode = clean(pd.concat([df, other], ignore_index=True), bounds, CLEANING, 2.0)
    assert per_episode["episode"].tolist() == [0, 1]
    assert per_episode["rows_in"].tolist() == [len(df), len(other)]
    second = per_episode.iloc[1]
    assert (second["settle"], second["flipped"], second["edge"]) == (50, 0, 0)
    assert second["window_past_end"] == 100 and second["rows_out"] == len(other) - 150
    drops = per_episode.iloc[0]
    assert drops["rows_in"] == len(df)
    assert drops["settle"] == 50
    assert drops["flipped"] == 24
    # From the first pose within 0.44 m of x = 6 (x >= 5.56 at t >= 9.12 s) to the end.
    assert drops["edge"] == int((df["x"] > 6.0 - 0.44).sum())
    assert (
        sum(drops[k] for k in ("settle", "flipped", "edge", "window_past_end")) + drops["rows_out"]
        == drops["rows_in"]
    )
    out = out[out["episode"] == 0]
    assert (out["t"] >= 1.0).all() and (out["x"] < 5.56).all()
    assert np.isfinite(out["advancement"]).all()


def test_drops_table_per_run(tmp_path):
    import json

    from krocktrav.data.advancement import run, summarise_drops
    from krocktrav.world.heightmap import Heightmap

    hm = tmp_path / "m.npy"
    Heightmap(np.zeros((201, 301), np.float32), 0.02, (0.0, 0.0)).save(hm)
    runs = [straight(episode=0), straight(episode=1, yaw=-1.0, speed=0.5)]
    df = pd.concat(runs, ignore_index=True)
    df.to_parquet(tmp_path / "log.parquet")
    cfg = {"cleaning": CLEANING, "advancement": {"window_s": 2.0}}
    run(
        cfg,
        str(tmp_path / "log.parquet"),
        str(hm),
        str(tmp_path / "a.parquet"),
        str(tmp_path / "a.drops.json"),
    )
    drops = json.loads((tmp_path / "a.drops.json").read_text())
    assert drops["rows_in"] == len(df) and len(drops["episodes"]) == 2
    table = summarise_drops([str(tmp_path / "a.drops.json")], str(tmp_path / "drops.csv"))
    back = pd.read_csv(tmp_path / "drops.csv")
    assert len(back) == 2 and back["rows_in"].sum() == len(df)
    assert (
        back["rows_in"]
        == back[["settle", "flipped", "edge", "window_past_end", "rows_out"]].sum(axis=1)
    ).all()
    assert table["edge"].iloc[1] > 0  # yaw -1 walks towards y = 0 and reaches the margin
