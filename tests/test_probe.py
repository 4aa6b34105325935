"""Hand-made probe terrain: the family's cells, the simulator's 'cells' spawn, real PyBullet
episodes at those cells, and the comparison of a real network with the simulator."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from conftest import ROOT
from krocktrav.config import validate
from krocktrav.errors import KrockError, SpecError
from krocktrav.sim.simulate import job_rng, run_job, spawn_poses
from krocktrav.world import spec as kspec
from krocktrav.world import terrain
from krocktrav.world.heightmap import Heightmap

PROBE_SPECS = sorted((ROOT / "maps/probe").glob("probe_*.yaml"))


def _spec(tmp_path, name="p.yaml", size=(4.8, 3.0), **params):
    p = tmp_path / name
    body = {
        "family": "probe",
        "seed": 0,
        "size_m": list(size),
        "resolution_m": 0.02,
        "params": {"obstacle": "wall", "magnitude": [0.02, 0.30], "columns": 2, **params},
    }
    p.write_text(yaml.safe_dump(body))
    return p


# ---------------------------------------------------------------- the family and its cells


def test_shipped_probe_maps_lay_out_their_grids():
    assert {p.stem for p in PROBE_SPECS} >= {
        "probe_wall",
        "probe_step_up",
        "probe_step_down",
        "probe_ramp",
        "probe_trench",
    }
    total = 0
    for p in PROBE_SPECS:
        hm = terrain.generate(p)
        probe, cells = hm.meta["probe"], hm.meta["cells"]
        assert len(cells) == len(probe["columns"]) * len(probe["rows"]) > 1, p.stem
        total += len(cells)
        for c in cells:
            x0, x1, y0, y1 = c["lane_m"]
            # The start pose and the spawn lie in their lane, away from the map's edge.
            assert x0 < c["spawn_x"] <= c["x"] < x1 and y0 < c["y"] < y1, (p.stem, c)
            assert min(hm.distance_to_edge(c["spawn_x"], c["y"]), x1 - c["x"]) > 0.44
            assert c["magnitude"] == probe["columns"][c["col"]]
            assert c["distance_m"] == probe["rows"][c["row"]]
        lanes = np.array([c["lane_m"] for c in cells])
        # Lanes tile the grid without overlapping: every pair is apart in x or in y.
        for i in range(len(lanes)):
            a, b = lanes[i], lanes[i + 1 :]
            apart = (b[:, 0] >= a[1] - 1e-9) | (b[:, 1] <= a[0] + 1e-9)
            apart |= (b[:, 2] >= a[3] - 1e-9) | (b[:, 3] <= a[2] + 1e-9)
            assert apart.all(), p.stem
    # The default grid stays cheap to simulate (docs/explain.md: under 100 cells).
    assert 60 <= total <= 100


def test_wall_cells_have_their_height_at_their_distance():
    hm = terrain.generate(ROOT / "maps/probe/probe_wall.yaml")
    assert hm.meta["probe"]["obstacle"] == "wall"
    for c in hm.meta["cells"]:
        edge = c["x"] + c["distance_m"]
        y = c["y"]
        h_before, h_in, h_after = hm.height_at([edge - 0.03, edge + 0.05, edge + 0.13], y)
        assert h_before == 0 and h_after == 0, c
        assert h_in == pytest.approx(c["magnitude"], abs=1e-6), c
        # Nothing else in the lane: the patch sees one wall.
        x0, x1, y0, y1 = c["lane_m"]
        cols = slice(int(np.ceil(x0 / 0.02)), int(x1 / 0.02))
        rows = slice(int(np.ceil(y0 / 0.02)), int(y1 / 0.02))
        lane = hm.heights[rows, cols]
        assert set(np.unique(lane)) == {0.0, np.float32(c["magnitude"])}, c


def test_steps_ramps_and_trenches_follow_their_magnitude():
    maps = {p.stem: terrain.generate(p) for p in PROBE_SPECS}
    for name, sign in (("probe_step_up", 1), ("probe_step_down", -1)):
        for c in maps[name].meta["cells"]:
            edge = c["x"] + c["distance_m"]
            h = maps[name].height_at([edge - 0.03, edge + 0.03, c["lane_m"][1] - 0.05], c["y"])
            assert h[0] == 0 and h[1] == h[2] == pytest.approx(sign * c["magnitude"], abs=1e-6)
    for c in maps["probe_ramp"].meta["cells"]:
        edge = c["x"] + c["distance_m"]
        h = maps["probe_ramp"].height_at([edge - 0.02, edge + 0.5], c["y"])
        assert h[0] == 0 and h[1] == pytest.approx(0.5 * np.tan(np.radians(c["magnitude"])), 1e-3)
    trench = maps["probe_trench"]
    for c in trench.meta["cells"]:
        edge, w = c["x"] + c["distance_m"], c["magnitude"]
        h = trench.height_at([edge - 0.03, edge + w + 0.03], c["y"])
        assert h[0] == 0 and h[1] == 0, c
        row = trench.heights[int(round(c["y"] / 0.02))]
        x0, x1 = c["lane_m"][:2]
        lane = row[int(np.ceil(x0 / 0.02)) : int(x1 / 0.02)]
        # The trench is its width in whole pixels, 30 cm deep.
        assert (lane == np.float32(-0.3)).sum() == round(w / 0.02), c
        assert set(np.unique(lane)) == {np.float32(-0.3), 0.0}


def test_probe_specs_too_small_or_scaled_are_refused(tmp_path):
    with pytest.raises(SpecError, match=r"p\.yaml.*'size_m'.*at least \[4\.80"):
        terrain.generate(_spec(tmp_path, size=(4.0, 3.0)))
    with pytest.raises(SpecError, match="'params.obstacle'"):
        kspec.load_spec(_spec(tmp_path, obstacle="cliff"))
    with pytest.raises(SpecError, match="'params.magnitude'"):
        kspec.load_spec(_spec(tmp_path, magnitude=-0.1))
    p = _spec(tmp_path)
    spec = yaml.safe_load(p.read_text())
    p.write_text(yaml.safe_dump({**spec, "height_scales": [1, 2]}))
    with pytest.raises(SpecError, match="'height_scales'"):
        terrain.generate(p, 2.0)


# ---------------------------------------------------------------- the simulator's spawn


def test_cells_spawn_repeats_each_cell_with_seeded_jitter(tmp_path):
    hm = terrain.generate(_spec(tmp_path))
    cells = hm.meta["cells"]
    a = spawn_poses(job_rng("p", 0), hm, 3, 0.44, "cells", cell_jitter=(0.02, 0.05))
    b = spawn_poses(job_rng("p", 0), hm, 3, 0.44, "cells", cell_jitter=(0.02, 0.05))
    c = spawn_poses(job_rng("p", 1), hm, 3, 0.44, "cells", cell_jitter=(0.02, 0.05))
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.shape == (3 * len(cells), 3)
    want = np.repeat([[x["spawn_x"], x["spawn_y"], x["yaw"]] for x in cells], 3, axis=0)
    d = a - want
    assert np.abs(d[:, :2]).max() <= 0.02 and np.abs(d[:, 2]).max() <= 0.05
    assert np.abs(d).min() > 0  # jittered, not on the grid
    flat = Heightmap(np.zeros((100, 100), np.float32), 0.02)
    with pytest.raises(KrockError, match="spawn 'cells' needs a map that lays out cells"):
        spawn_poses(job_rng("p", 0), flat, 1, 0.44, "cells")


@pytest.fixture(scope="module")
def small_probe(tmp_path_factory):
    """The small study's probe map (a 2 cm and a 30 cm wall at the start pose), simulated
    by the real simulator: one job, one episode per cell."""
    from krocktrav.data.poses import mcap_to_parquet

    d = tmp_path_factory.mktemp("probe")
    hm = terrain.generate(ROOT / "tests/maps/small_probe.yaml")
    hm.save(d / "small_probe.npy")
    cfg = validate({"maps": {"train": ["x"], "test": ["y"]}})
    cfg["robot"]["urdf"] = str(ROOT / "robots/krock/krock.urdf")
    run_job(cfg, "small_probe", str(d / "small_probe.npy"), 0, str(d / "seed0.mcap"))
    mcap_to_parquet(str(d / "seed0.mcap"), str(d / "seed0.parquet"))
    return cfg, d


def test_probe_map_simulates_one_short_episode_per_cell(small_probe):
    import pandas as pd

    from krocktrav.data.poses import read_mcap

    cfg, d = small_probe
    _, meta = read_mcap(d / "seed0.mcap")
    assert meta["job"]["spawn"] == "cells"
    assert meta["job"]["episode_s"] == cfg["probe"]["episode_s"] != cfg["simulation"]["episode_s"]
    hm = Heightmap.load(d / "small_probe.npy")
    eps = meta["episodes"]
    assert len(eps) == len(hm.meta["cells"]) == 2
    for e, c in zip(eps, hm.meta["cells"], strict=True):
        assert abs(e["x"] - c["spawn_x"]) <= 0.02 and abs(e["y"] - c["spawn_y"]) <= 0.02
    poses = pd.read_parquet(d / "seed0.parquet")
    assert poses["t"].max() == pytest.approx(cfg["probe"]["episode_s"])


# ---------------------------------------------------------------- network against simulator


def test_window_starts_at_the_calibrated_steady_start():
    from krocktrav.sim.robot import STRIDE_HZ
    from krocktrav.use import probe

    assert probe.RAMP_IN_S == pytest.approx(1.0 / STRIDE_HZ)
    assert probe.window_start_s({"drop_first_s": 1.0}, {"steady_start_s": 2.6}) == 2.6
    assert probe.window_start_s({"drop_first_s": 1.0}, {}) == pytest.approx(2.25)


def _outcomes(small_probe, poses=None):
    import pandas as pd

    from krocktrav.use.probe import episode_outcomes

    cfg, d = small_probe
    hm = Heightmap.load(d / "small_probe.npy")
    poses = pd.read_parquet(d / "seed0.parquet") if poses is None else poses
    return hm, episode_outcomes(poses, hm, 2.25, 2.0, 0.19, 2.0, 0.44)


def test_simulator_walks_over_the_low_wall_and_not_the_high_one(small_probe):
    hm, eps = _outcomes(small_probe)
    assert list(eps["cell"]) == [0, 1]
    low, high = eps.iloc[0], eps.iloc[1]
    assert low["outcome"] == "success" and low["advancement"] > 0.4
    assert high["outcome"] == "short" and high["advancement"] < 0.1
    # Over the low wall the window starts near the cell's start pose (the robot spawned
    # lead_m behind it); the high one, right at the start pose, stops the head before it.
    c0, c1 = hm.meta["cells"]
    assert abs(low["x"] - c0["x"]) < 0.1 and abs(low["y"] - c0["y"]) < 0.05
    assert c1["x"] - 0.25 < high["x"] < c1["x"] - 0.05


def test_flips_fail_edges_are_censored_and_short_episodes_are_refused(small_probe):
    import pandas as pd

    from krocktrav.errors import DataError

    _, d = small_probe
    poses = pd.read_parquet(d / "seed0.parquet")
    # Episode 0 ends at 3 s on its back (tilted 3 rad about x); episode 1 at 3 s at the
    # map's edge: what the simulator logs when it stops an episode early.
    cut_ = poses[(poses["episode"] == 1) | (poses["t"] <= 3.0)].copy()
    cut_ = cut_[(cut_["episode"] == 0) | (cut_["t"] <= 3.0)].copy()
    last0 = cut_.index[(cut_["episode"] == 0)][-1]
    cut_.loc[last0, ["qx", "qy", "qz", "qw"]] = [np.sin(1.5), 0.0, 0.0, np.cos(1.5)]
    last1 = cut_.index[(cut_["episode"] == 1)][-1]
    cut_.loc[last1, ["x", "y"]] = [0.2, 1.5]
    # The reasons the simulator records with them (the pose table's end_reason column).
    if "end_reason" in cut_.columns:
        reason = np.where(cut_["episode"] == 0, "flipped", "edge")
        cut_["end_reason"] = pd.Categorical(reason, categories=cut_["end_reason"].cat.categories)
    _, eps = _outcomes(small_probe, cut_)
    assert list(eps["outcome"]) == ["flipped", "censored"]
    # An episode that simply stops before its window ends: the config is too short.
    short = poses[poses["t"] <= 3.5]
    with pytest.raises(DataError, match="raise probe.episode_s"):
        _outcomes(small_probe, short)
    # A pose table of another map (other cell count) is refused.
    with pytest.raises(DataError, match="1 cells|2 cells"):
        _outcomes(small_probe, poses[poses["episode"] == 0])


@pytest.fixture(scope="module")
def network():
    """A real (untrained, seeded) network of the registry behind the Predictor."""
    import torch

    from krocktrav.data.patches import PatchGeometry
    from krocktrav.learn import models
    from krocktrav.learn.predictor import Predictor

    torch.manual_seed(0)
    geo = PatchGeometry(0.02, 0.4, 0.92, 67)
    g = {"resolution_m": 0.02, "behind_m": 0.4, "ahead_m": 0.92, "pixels": 67}
    g |= {"pose_row": geo.pose_row, "pose_col": geo.pose_col}
    return Predictor("cnn", g, 1.0, models.build("cnn", 67).eval()), geo


def test_compare_puts_the_network_at_each_cells_start_pose(small_probe, network):
    import pandas as pd

    from krocktrav.data.patches import cut
    from krocktrav.use.probe import CELL_COLUMNS, compare

    model, geo = network
    hm, eps = _outcomes(small_probe)
    # Two seeds: the second seed's episodes as a copy whose high wall was climbed.
    more = eps.assign(seed=1)
    more.loc[1, ["advancement", "outcome"]] = [0.5, "success"]
    both = pd.concat([eps, more], ignore_index=True)
    t = compare(hm, both, model, "model.pt", "small_probe")
    assert list(t.columns) == CELL_COLUMNS and len(t) == 2
    cells = hm.meta["cells"]
    xs, ys = [c["x"] for c in cells], [c["y"] for c in cells]
    want = model.predict(cut(hm, xs, ys, [0.0, 0.0], geo)[0])
    assert np.allclose(t["p_network"], want)
    actual = model.predict(cut(hm, both["x"], both["y"], both["yaw"], geo)[0])
    assert np.allclose(t["p_network_actual"], [actual[[0, 2]].mean(), actual[[1, 3]].mean()])
    assert list(t["episodes"]) == [2, 2] and list(t["successes"]) == [2, 1]
    assert list(t["sim_share"]) == [1.0, 0.5]
    # A 1-1 tie is no majority: the high wall counts as not traversable.
    assert list(t["sim_traversable"]) == [True, False]
    assert list(t["agree"]) == list((t["p_network"] >= 0.5) == t["sim_traversable"])
    assert t["magnitude"].tolist() == [0.02, 0.30] and set(t["unit"]) == {"m"}


def test_agreement_counts_cells_and_lists_disagreements(small_probe, network, tmp_path):
    import pandas as pd

    from krocktrav.use.probe import agreement, compare

    model, _ = network
    hm, eps = _outcomes(small_probe)
    t = compare(hm, eps, model, "model.pt", "small_probe")
    # Two maps: as simulated, and one where the network is made to say the opposite.
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    t.to_parquet(a)
    flip = t.assign(map="other", p_network=1.0 - t["sim_share"])
    flip["network_traversable"] = flip["p_network"] >= 0.5
    flip["agree"] = flip["network_traversable"] == flip["sim_traversable"]
    flip.to_parquet(b)
    s = agreement([str(a), str(b)], tmp_path / "a.json", tmp_path / "d.csv", tmp_path / "a.png")
    assert s["cells"] == 4 and s["maps"]["other"]["agree"] == 0
    assert s["agree"] == int(t["agree"].sum()) and s["share"] == s["agree"] / 4
    dis = pd.read_csv(tmp_path / "d.csv")
    assert len(dis) == 4 - s["agree"] and set(dis["map"]) >= {"other"}
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
