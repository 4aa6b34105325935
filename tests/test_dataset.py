"""Dataset assembly from real patch folders: roles, splits by run or map, the card."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pandas as pd
import pytest
from PIL import Image

# The calibration the patch tests use (a footprint and steady windows like the study's).
from test_patches import CAL

from krocktrav.data.dataset import PatchSet, build, build_test_set, roles
from krocktrav.data.dataset_card import card
from krocktrav.data.patches import run
from krocktrav.files import write_json, write_parquet
from krocktrav.world.heightmap import Heightmap

PATCHES = {
    "rate_hz": 5,
    "threshold_m": None,
    "threshold_fraction": 0.28,
    "fill_m": 0.0,
    "resolution_m": 0.04,
    "max_outside_fraction": 1.0,
}
MAPS = ["bumps_a", "bumps_b", "bumps_c", "quarry"]
COUNTS = {"rows_in": 200, "settle": 50, "ramp_in": 65, "flipped": 0, "edge": 0}
COUNTS |= {"window_past_end": 0, "rows_out": 85, "failure_window": 0}


def _episode(name: str, seed: int, episode: int, rng) -> pd.DataFrame:
    t = np.arange(1.0, 4.0, 0.02)
    yaw = rng.uniform(-np.pi, np.pi)
    x0, y0 = rng.uniform(1.5, 2.5, 2)
    return pd.DataFrame(
        {
            "map": name,
            "seed": np.int32(seed),
            "episode": np.int32(episode),
            "t": t,
            "x": x0 + 0.2 * (t - 1) * np.cos(yaw),
            "y": y0 + 0.2 * (t - 1) * np.sin(yaw),
            "z": 0.1,
            "roll": 0.0,
            "pitch": 0.0,
            "yaw": yaw,
            "heading": yaw,
            # bumps_c: every window walks far (a single-class map).
            "advancement": rng.uniform(0.5 if name == "bumps_c" else -0.2, 0.7, len(t)),
            # On quarry the first episode of seed 1 flips: its last second of windows reach it.
            "failure": (name == "quarry") & (seed == 1) & (episode == 0) & (t >= 3.0),
        }
    )


@pytest.fixture(scope="module")
def patch_dirs(tmp_path_factory) -> list[str]:
    """Four maps cut by the real patches.run: 2 seeds x 3 episodes each."""
    root = tmp_path_factory.mktemp("study")
    write_json(root / "calibration.json", CAL)
    cfg = {"patches": PATCHES, "robot": {}}
    dirs = []
    for k, name in enumerate(MAPS):
        rng = np.random.default_rng(k)
        Heightmap(rng.normal(0, 0.05, (101, 101)), 0.04).save(root / f"{name}.npy")
        runs, drops = [], []
        for seed in (0, 1):
            p = root / f"{name}_seed{seed}.parquet"
            write_parquet(p, pd.concat([_episode(name, seed, e, rng) for e in range(3)]))
            runs.append(str(p))
            flips = name == "quarry" and seed == 1
            ends = ["flipped" if flips and e == 0 else "time" for e in range(3)]
            episodes = [
                {"map": name, "seed": seed, "episode": e, "end_reason": end, **COUNTS}
                for e, end in enumerate(ends)
            ]
            drops.append(str(root / f"{name}_seed{seed}.drops.json"))
            write_json(drops[-1], {"episodes": episodes})
        run(
            cfg,
            str(root / f"{name}.npy"),
            runs,
            str(root / "calibration.json"),
            str(root / "patches" / name),
            drops,
        )
        dirs.append(str(root / "patches" / name))
    return dirs


def _cfg(validation_by="runs", **maps):
    return {
        "maps": {"train": ["bumps_*"], "validation": [], "test": ["quarry"], **maps},
        "dataset": {"validation_by": validation_by, "validation_fraction": 0.25, "seed": 0},
    }


def _build(cfg: dict, patch_dirs: list[str], out) -> dict:
    """What the workflow runs: dataset (train/validation), test-set per test map, the card."""
    by_name = {d.rsplit("/", 1)[1]: d for d in patch_dirs}
    r = roles(list(by_name), cfg["maps"], cfg["dataset"]["validation_by"])
    build(cfg, r["train"], r["validation"], [by_name[m] for m in r["train"] + r["validation"]], out)
    splits = [f"{out}/train.parquet", f"{out}/validation.parquet"]
    for m in r["test"]:
        build_test_set(by_name[m], f"{out}/geometry.json", f"{out}/test_{m}.parquet")
        splits.append(f"{out}/test_{m}.parquet")
    return card(cfg, splits, patch_dirs, out)


def test_split_by_runs_holds_out_whole_runs_and_tests_each_map_alone(patch_dirs, tmp_path):
    c = _build(_cfg(), patch_dirs, str(tmp_path))
    train = pd.read_parquet(tmp_path / "train.parquet")
    val = pd.read_parquet(tmp_path / "validation.parquet")
    test = pd.read_parquet(tmp_path / "test_quarry.parquet")
    key = ["map", "seed", "episode"]
    train_runs = set(map(tuple, train[key].drop_duplicates().to_numpy()))
    val_runs = set(map(tuple, val[key].drop_duplicates().to_numpy()))
    assert not train_runs & val_runs and len(train_runs | val_runs) == 18
    assert len(val_runs) == round(0.25 * 18)  # an exact share of the runs
    assert set(test["map"]) == {"quarry"} and "quarry" not in set(train["map"]) | set(val["map"])
    assert c["splits"]["validation"]["runs"] == len(val_runs)
    assert c["maps"]["quarry"]["role"] == "test"
    n = sum(len(pd.read_parquet(f"{d}/samples.parquet")) for d in patch_dirs)
    assert len(train) + len(val) + len(test) == n
    # Split tables name a map and an index, never a path.
    assert not any(train[col].astype(str).str.contains("/").any() for col in train.columns)


def test_patchset_gathers_the_indexed_patches_by_memory_map(patch_dirs, tmp_path):
    _build(_cfg(), patch_dirs, str(tmp_path))
    ps = PatchSet(tmp_path / "validation.parquet", patch_dirs)
    rows = np.array([len(ps) - 1, 0, 3])
    got = ps.patches(rows)
    dirs = {d.rsplit("/", 1)[1]: d for d in patch_dirs}
    for j, r in enumerate(rows):
        s = ps.samples.iloc[r]
        ref = np.load(f"{dirs[s['map']]}/patches.npy")[s["index"]]
        assert np.array_equal(got[j], ref)
    assert isinstance(next(iter(ps._arrays.values())), np.memmap)
    assert ps.labels.tolist() == ps.samples["label"].tolist()
    with pytest.raises(ValueError, match="no patch folder given for maps"):
        PatchSet(tmp_path / "validation.parquet", patch_dirs[:1])


def test_split_by_maps(patch_dirs, tmp_path):
    c = _build(_cfg("maps", validation=["bumps_c"]), patch_dirs, str(tmp_path))
    assert c["roles"] == {
        "train": ["bumps_a", "bumps_b"],
        "validation": ["bumps_c"],
        "test": ["quarry"],
    }
    assert set(pd.read_parquet(tmp_path / "validation.parquet")["map"]) == {"bumps_c"}
    assert set(pd.read_parquet(tmp_path / "train.parquet")["map"]) == {"bumps_a", "bumps_b"}


def test_card_reports_counts_balance_histograms_and_gallery(patch_dirs, tmp_path):
    c = _build(_cfg(), patch_dirs, str(tmp_path))
    assert json.loads((tmp_path / "card.json").read_text()) == json.loads(json.dumps(c))
    for name, s in c["splits"].items():
        df = pd.read_parquet(tmp_path / f"{name}.parquet")
        assert s["samples"] == len(df) and s["traversable"] == int(df["label"].sum())
        assert s["traversable"] + s["not_traversable"] == s["samples"]
    bumps = pd.read_parquet(f"{patch_dirs[0]}/samples.parquet")
    assert c["maps"]["bumps_a"]["traversable"] == int(bumps["label"].sum())
    # Flips per map (episodes the simulator ended as flipped) and the windows reaching them.
    q = c["maps"]["quarry"]
    assert q["flips"] == 1 and q["episodes"]["simulated"] == 6
    assert q["flip_fraction"] == pytest.approx(1 / 6)
    quarry = pd.read_parquet(f"{patch_dirs[3]}/samples.parquet")
    assert q["failure_windows"] == int(quarry["failure"].sum()) == 5  # t = 3.0 ... 3.8 s at 5 Hz
    assert (quarry.loc[quarry["failure"], "label"] == 0).all()
    # Counts per run, for intervals over runs; single-class maps flagged for the means.
    assert q["runs"] == 6 and q["samples_per_run"]["mean"] == pytest.approx(len(quarry) / 6)
    assert c["single_class_maps"] == ["bumps_c"] and not c["maps"]["bumps_a"]["single_class"]
    md = (tmp_path / "card.md").read_text()
    assert "| test_quarry |" in md and "| bumps_a | train |" in md and "gallery.png" in md
    assert "**single class**" in md and "| 5 / 0 / 1 |" in md
    for png in ("gallery.png", "advancement.png"):
        with Image.open(tmp_path / png) as im:
            assert im.format == "PNG" and im.size[0] > 300


def test_bad_inputs_fail_clearly(patch_dirs, tmp_path):
    train = patch_dirs[:3]
    names = [d.rsplit("/", 1)[1] for d in train]
    with pytest.raises(FileNotFoundError, match="has no samples.parquet"):
        build(_cfg(), names, [], [*train, str(tmp_path / "missing")], str(tmp_path / "a"))
    with pytest.raises(ValueError, match="match both"):
        roles(MAPS, _cfg(test=["quarry", "bumps_a"])["maps"])
    with pytest.raises(ValueError, match="validation_by is 'runs' but validation maps"):
        build(_cfg(), names[:2], names[2:], train, str(tmp_path / "v"))
    # A map cut with another geometry cannot join the others, nor be tested on.
    odd = tmp_path / "patches" / "bumps_z"
    odd.mkdir(parents=True)
    shutil.copy(f"{patch_dirs[0]}/patches.npy", odd / "patches.npy")
    s = pd.read_parquet(f"{patch_dirs[0]}/samples.parquet").assign(map="bumps_z")
    write_parquet(odd / "samples.parquet", s)
    geo = json.loads(open(f"{patch_dirs[0]}/geometry.json").read())
    write_json(odd / "geometry.json", {**geo, "pixels": geo["pixels"] + 2})
    with pytest.raises(ValueError, match="geometry of map bumps_z differs"):
        build(_cfg(), [*names, "bumps_z"], [], [*train, str(odd)], str(tmp_path / "c"))
    build(_cfg(), names, [], train, str(tmp_path / "d"))
    with pytest.raises(ValueError, match="bumps_z/geometry.json: patch geometry differs"):
        build_test_set(
            str(odd), str(tmp_path / "d/geometry.json"), str(tmp_path / "d/test_z.parquet")
        )
    with pytest.raises(ValueError, match="maps.validation matches no map"):
        roles(MAPS, _cfg("maps")["maps"], "maps")
