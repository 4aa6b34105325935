"""The config is checked against the schema before any job runs."""

from __future__ import annotations

import copy

import pytest
import yaml

from conftest import ROOT, copy_project, small_config_with, snakemake
from krocktrav.config import ConfigError, load, sweep_points, validate

SMALL = yaml.safe_load((ROOT / "tests/configs/small.yaml").read_text())


broken = small_config_with  # the small config with one key changed


@pytest.mark.parametrize(
    "path, value, expected",
    [
        ("simulation.episodez_s", 10, "unknown key 'simulation.episodez_s'"),
        ("colour", "red", "unknown key 'colour'"),
        (
            "simulation.episode_s",
            "ten",
            "key 'simulation.episode_s': 'ten' is not of type 'number'",
        ),
        ("simulation.episode_s", -1.0, "key 'simulation.episode_s'"),
        ("simulation.seeds", [], "key 'simulation.seeds'"),
        ("advancement.window_s", 0, "key 'advancement.window_s'"),
        ("robot.gait", "sprint", "key 'robot.gait'"),
        (
            "train.sweep",
            [{"model": ["cnn"], "seed": [0], "lr": [-0.1]}],
            "key 'train.sweep.0.lr.0'",
        ),
        (
            "train.sweep",
            [{"model": ["cnn"], "seed": [0], "learning_rate": [0.1]}],
            "unknown key 'train.sweep.0.learning_rate'",
        ),
        ("train.sweep", [{"model": ["microresnt"], "seed": [0]}], "key 'train.sweep.0.model.0'"),
        ("patches.threshold_fraction", 1.5, "key 'patches.threshold_fraction'"),
        ("dataset.validation_by", "luck", "key 'dataset.validation_by'"),
        ("second_round.spawn", "clever", "key 'second_round.spawn'"),
        (
            "second_round",
            {"seeds": [1, 7], "spawn": "random"},
            "key 'second_round.seeds': [1] are first-round seeds too",
        ),
        ("second_round", {"seeds": [7]}, "key 'second_round.model': spawn 'uncertain' needs"),
    ],
)
def test_broken_config_names_the_key(path, value, expected):
    with pytest.raises(ConfigError) as e:
        validate(broken(path, value))
    assert expected in str(e.value)


def test_missing_required_section():
    cfg = copy.deepcopy(SMALL)
    del cfg["maps"]
    with pytest.raises(ConfigError, match="'maps' is a required property"):
        validate(cfg)


def test_defaults_filled_and_sweep_points():
    cfg = validate(SMALL)
    assert cfg["advancement"]["window_s"] == 2.0
    assert cfg["robot"]["gait"] == "normal"
    points = sweep_points(cfg)
    assert [p["model"] for p in points] == ["cnn", "cnn", "hog_rf"]
    assert [p["seed"] for p in points] == [0, 1, 0]
    assert all(p["epochs"] == SMALL["train"]["epochs"] for p in points if p["model"] != "hog_rf")


def test_rule_json_config_is_validated_too():
    with pytest.raises(ConfigError, match="advancement.window_s"):
        load('{"advancement": {"window_s": -2}}')
    assert load('{"advancement": {"window_s": 3}}')["advancement"]["window_s"] == 3


def test_the_default_config_is_valid():
    validate(yaml.safe_load((ROOT / "config.yaml").read_text()), "config.yaml")


def _merged(base: dict, over: dict) -> dict:
    """Snakemake's --configfile A B: B's sections update A's, key by key."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


@pytest.mark.parametrize("overlay", sorted(p.name for p in (ROOT / "configs").glob("*.yaml")))
def test_every_overlay_on_the_default_config_is_valid(overlay):
    base = yaml.safe_load((ROOT / "config.yaml").read_text())
    over = yaml.safe_load((ROOT / "configs" / overlay).read_text())
    assert over, overlay
    validate(_merged(base, over), f"configs/{overlay}")


def test_snakemake_stops_before_any_job(tmp_path):
    work = copy_project(tmp_path)
    (work / "bad.yaml").write_text(yaml.safe_dump(broken("simulation.episode_s", -3)))
    res = snakemake(work, "-n", "--cores", "1", "--configfile", "bad.yaml")
    assert res.returncode != 0
    assert "key 'simulation.episode_s'" in res.stdout + res.stderr
    assert not (work / "results").exists()


def test_a_second_round_refuses_a_model_it_would_retrain(tmp_path):
    """second_round.model must be a model file and not one of this study's: those train
    on the round it would choose (a cycle)."""
    import zipfile

    work = copy_project(tmp_path)
    for model, expected in (
        ("none.pt", "none.pt is not a model file"),
        ("results/small/models/p0/model.pt", "is a model of this study (results/small)"),
    ):
        cfg = broken("second_round", {"seeds": [5], "model": model})
        (work / "bad.yaml").write_text(yaml.safe_dump(cfg))
        if model != "none.pt":
            (work / model).parent.mkdir(parents=True)
            with zipfile.ZipFile(work / model, "w") as z:
                z.writestr("archive/data.pkl", b"")
        res = snakemake(work, "-n", "--cores", "1", "--configfile", "bad.yaml")
        assert res.returncode != 0 and expected in res.stdout + res.stderr, res.stderr[-2000:]


def test_unknown_map_pattern_is_named(tmp_path):
    work = copy_project(tmp_path)
    (work / "bad.yaml").write_text(yaml.safe_dump(broken("maps.train", ["nowhere_*"])))
    res = snakemake(work, "-n", "--cores", "1", "--configfile", "bad.yaml")
    assert res.returncode != 0
    assert "maps.train" in res.stdout + res.stderr
