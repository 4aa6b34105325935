"""A second campaign round where the first model is uncertain (krocktrav.sim.second_round):
the uncertainty of a pose, the spawns drawn from it, and a real simulation job started
there."""

from __future__ import annotations

import json

import numpy as np
import pytest

from krocktrav.errors import DataError
from krocktrav.sim import second_round
from krocktrav.use.oriented_maps import OrientedMaps, save
from krocktrav.world.heightmap import Heightmap


def _maps(probs: np.ndarray, spacing: float = 0.1) -> OrientedMaps:
    k, ny, nx = probs.shape
    return OrientedMaps(
        probs, 2 * np.pi * np.arange(k) / k, spacing * np.arange(nx), spacing * np.arange(ny)
    )


def _stripe(k: int = 8, n: int = 41) -> np.ndarray:
    """Sure everywhere (0.95) but a band 0.5 wide at x 2.0-2.4 m where it is a coin flip."""
    probs = np.full((k, n, n), 0.95, np.float32)
    probs[:, :, 20:25] = 0.5
    return probs


def test_entropy_is_one_bit_at_a_coin_flip_and_none_when_sure():
    h = second_round.entropy_bits(np.array([0.5, 0.0, 1.0, 0.9, np.nan]))
    assert h[0] == pytest.approx(1.0) and h[1] < 1e-9 and h[2] < 1e-9
    assert h[3] == pytest.approx(0.469, abs=1e-3) and np.isnan(h[4])


def test_a_pose_is_as_uncertain_as_the_line_ahead_of_it():
    maps = _maps(_stripe())
    score = second_round.path_uncertainty(maps, ahead_m=1.0)
    sure = second_round.entropy_bits(0.95)
    # Facing +x (heading 0) from x = 1.5 m: 11 points 1.5-2.5 m, 5 of them in the band.
    assert score[0, 20, 15] == pytest.approx((6 * sure + 5) / 11)
    # Facing -x from there: the line runs 0.5-1.5 m, all sure.
    assert score[4, 20, 15] == pytest.approx(sure)
    # Facing +x near the right edge: the line leaves the grid, unknown.
    assert np.isnan(score[0, 20, 35])
    # A NaN on the line (unknown ground) makes the pose unknown.
    probs = _stripe()
    probs[0, 20, 18] = np.nan
    assert np.isnan(second_round.path_uncertainty(_maps(probs), 1.0)[0, 20, 15])


def test_spawns_go_where_the_model_is_least_sure_and_repeat_with_the_seed():
    probs = _stripe()
    hm = Heightmap(np.zeros((201, 201), np.float32), 0.02, (0.0, 0.0))
    maps = _maps(probs)
    draw = lambda seed: second_round.uncertain_spawns(  # noqa: E731
        np.random.default_rng(seed), hm, maps, 200, 0.6, 0.1, 1.0
    )
    spawns = draw(0)
    assert spawns.shape == (200, 3) and np.array_equal(spawns, draw(0))
    assert not np.array_equal(spawns, draw(1))
    x, y, yaw = spawns.T
    assert (x >= 0.6).all() and (x <= 3.4).all() and (y >= 0.6).all() and (y <= 3.4).all()
    # The 10% most uncertain poses sit in the band or face it from up to 1 m away: x
    # within 1.0-3.4 m, facing it (cos yaw towards the band) or inside it.
    score = second_round.path_uncertainty(maps, 1.0)
    r, c = maps.cell(x, y)
    k = maps.heading_index(yaw)
    assert np.nanmean(score[k, r, c]) > 2 * np.nanmean(score)
    summary = second_round.summary(maps, spawns, 1.0)
    assert summary["spawn_mean_bits"] > 2 * summary["map_mean_bits"]
    # Within a cell and a heading bin of the chosen pose.
    assert np.abs(x - maps.xs[c]).max() <= 0.05 + 1e-9


def test_maps_with_nothing_known_are_refused_by_name():
    hm = Heightmap(np.zeros((201, 201), np.float32), 0.02, (0.0, 0.0))
    maps = _maps(np.full((8, 41, 41), np.nan, np.float32))
    with pytest.raises(DataError, match="acq/train_x: no pose at least 0.6 m"):
        second_round.uncertain_spawns(
            np.random.default_rng(0), hm, maps, 5, 0.6, 0.2, 1.0, source="acq/train_x"
        )


def test_a_simulation_job_starts_its_episodes_where_the_maps_are_uncertain(tmp_path):
    """A real PyBullet job given a folder of oriented maps (the acquisition rule's output):
    its episodes start among the 5% most uncertain poses, and its MCAP records how they
    were drawn."""
    from mcap.reader import make_reader

    from conftest import ROOT
    from krocktrav import config
    from krocktrav.sim.simulate import run_job

    hm = Heightmap(np.zeros((201, 201), np.float32), 0.02, (0.0, 0.0), {"spec": "flat4"})
    hm.save(tmp_path / "flat4.npy")
    maps = _maps(_stripe())
    save(maps, tmp_path / "acq")
    cfg = config.validate(
        {
            "maps": {"train": ["flat4"], "test": ["flat4"]},
            "simulation": {"episodes_per_job": 3, "episode_s": 1.5, "spawn_margin_m": 0.6},
            "advancement": {"window_s": 0.4},
            "second_round": {"seeds": [1], "model": "round1.pt", "top_fraction": 0.05},
        }
    )
    cfg["robot"]["urdf"] = str(ROOT / "robots/krock/krock.urdf")
    out = tmp_path / "seed1.mcap"
    run_job(cfg, "flat4", str(tmp_path / "flat4.npy"), 1, str(out), None, str(tmp_path / "acq"))
    with open(out, "rb") as f:
        meta = {m.name: json.loads(m.metadata["json"]) for m in make_reader(f).iter_metadata()}
    assert meta["job"]["spawn"] == "uncertain"
    drawn = meta["job"]["second_round"]
    assert drawn["top_fraction"] == 0.05 and drawn["spawn_mean_bits"] > drawn["map_mean_bits"]
    starts = np.array([[e["x"], e["y"], e["yaw"]] for e in meta["episodes"]])
    assert len(starts) == 3
    score = second_round.path_uncertainty(maps, 1.0)
    gx, gy = np.meshgrid(maps.xs, maps.ys)
    known = score[:, (gx >= 0.6) & (gx <= 3.4) & (gy >= 0.6) & (gy <= 3.4)]
    top = np.quantile(known[np.isfinite(known)], 0.95)
    r, c = maps.cell(starts[:, 0], starts[:, 1])
    assert (score[maps.heading_index(starts[:, 2]), r, c] >= top).all()
