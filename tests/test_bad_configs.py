"""Issue 24's hostile configs: every one refused before any job, with its key named.

Each row changes one key of the small config (tests/configs/small.yaml) to a bad value:
NaN and inf (which pass every `minimum`/`maximum` of a JSON schema), values that would ask
for days or terabytes, cross-field contradictions, repeated seeds and results folders
that are the project's own. A few rows also go through a real `snakemake -n`: the error
comes at parse time, before any job and before results/ exists.
"""

from __future__ import annotations

import pytest
import yaml

from conftest import ROOT, copy_project, small_config_with, snakemake
from krocktrav.config import ConfigError, validate

NAN, INF = float("nan"), float("inf")


broken = small_config_with  # the small config with one key changed


def sweep(**grid) -> list[dict]:
    return [{"model": ["cnn"], "seed": [0], **grid}]


# (key changed, bad value, the key the message must name)
BAD = [
    # NaN and inf: refused by key wherever they are.
    ("simulation.episode_s", NAN, "simulation.episode_s"),
    ("simulation.episode_s", INF, "simulation.episode_s"),
    ("advancement.window_s", NAN, "advancement.window_s"),
    ("advancement.window_s", INF, "advancement.window_s"),
    ("simulation.settle_s", NAN, "simulation.settle_s"),
    ("simulation.drop_height_m", NAN, "simulation.drop_height_m"),
    ("simulation.max_tilt_rad", INF, "simulation.max_tilt_rad"),
    ("cleaning.steady_tolerance", NAN, "cleaning.steady_tolerance"),
    ("patches.threshold_m", NAN, "patches.threshold_m"),
    ("patches.fill_m", -INF, "patches.fill_m"),
    ("patches.max_outside_fraction", NAN, "patches.max_outside_fraction"),
    ("dataset.validation_fraction", NAN, "dataset.validation_fraction"),
    ("train.lr", NAN, "train.lr"),
    ("train.sweep", sweep(lr=[NAN]), "train.sweep.0.lr.0"),
    ("train.augment.noise_m", INF, "train.augment.noise_m"),
    ("train.learning_curve.fractions", [NAN], "train.learning_curve.fractions.0"),
    ("evaluation.threshold", NAN, "evaluation.threshold"),
    ("probe.jitter_deg", NAN, "probe.jitter_deg"),
    ("explain.confident", NAN, "explain.confident"),
    ("plan.max_distance_m", NAN, "plan.max_distance_m"),
    ("plan.cost.failure_m", INF, "plan.cost.failure_m"),
    ("plan.terrain.slope_deg", [NAN, 15.0], "plan.terrain.slope_deg.0"),
    ("mlflow.timeout_s", NAN, "mlflow.timeout_s"),
    # Days or terabytes by accident: upper (and useful lower) bounds.
    ("simulation.episode_s", 1e12, "simulation.episode_s"),
    ("simulation.episodes_per_job", 10**9, "simulation.episodes_per_job"),
    ("simulation.pose_rate_hz", 1e-9, "simulation.pose_rate_hz"),
    ("simulation.spawn_margin_m", 1e9, "simulation.spawn_margin_m"),
    ("simulation.seeds", [2**40], "simulation.seeds.0"),
    ("simulation.seeds", list(range(5000)), "simulation.seeds"),
    ("patches.resolution_m", 1e-6, "patches.resolution_m"),
    ("patches.rate_hz", 1000, "patches.rate_hz"),
    ("travmap.headings", 10**8, "travmap.headings"),
    ("evaluation.bootstrap", 10**9, "evaluation.bootstrap"),
    ("train.epochs", 10**9, "train.epochs"),
    ("train.tail_epochs", 10**6, "train.tail_epochs"),
    ("train.batch_size", 10**7, "train.batch_size"),
    ("train.baseline.trees", 10**9, "train.baseline.trees"),
    ("train.sweep", sweep(seed=list(range(2000))), "train.sweep"),
    ("plan.time_limit_s", 1e9, "plan.time_limit_s"),
    ("plan.step_m", 1e-9, "plan.step_m"),
    ("plan.truth.headings", 10**6, "plan.truth.headings"),
    ("plan.pairs_per_map", 10**7, "plan.pairs_per_map"),
    # Wrong types.
    ("train.epochs", True, "train.epochs"),
    ("simulation.episode_s", "1e3", "simulation.episode_s"),
    # Relations between keys.
    ("plan.min_distance_m", 5.0, "plan.min_distance_m"),  # small.yaml: max_distance_m 3.5
    ("simulation.settle_s", 9.0, "simulation.settle_s"),  # episode_s 8
    ("advancement.window_s", 7.5, "advancement.window_s"),  # 7 s of walking
    ("cleaning.drop_first_s", 100.0, "cleaning.drop_first_s"),
    ("patches.rate_hz", 100, "patches.rate_hz"),  # poses are logged at 50 Hz
    ("probe.episode_s", 1.0, "probe.episode_s"),
    # Repeated seeds, in every seed list.
    ("simulation.seeds", [0, 0], "simulation.seeds"),
    ("simulation.calibration_seeds", [2, 2], "simulation.calibration_seeds"),
    ("simulation.test_seeds", [1, 1], "simulation.test_seeds"),
    ("simulation.test_seeds", {"small_test": [1, 1]}, "simulation.test_seeds.small_test"),
    ("simulation.test_seeds", {"small_test": []}, "simulation.test_seeds.small_test"),
    # Results that are the project, above it, or in a source folder.
    ("results", ".", "results"),
    ("results", "..", "results"),
    ("results", "../..", "results"),
    ("results", "/", "results"),
    ("results", "tests/maps", "results"),
    ("results", "tests", "results"),
    ("results", "workflow/out", "results"),
    ("results", "maps", "results"),
    ("results", "docs", "results"),
    ("results", "robots/krock/out", "results"),
]


def _id(row) -> str:
    key, value, _ = row
    text = repr(value)
    return f"{key}={text if len(text) < 24 else text[:20] + '...'}"


@pytest.mark.parametrize("path, value, key", BAD, ids=[_id(r) for r in BAD])
def test_bad_config_is_refused_naming_the_key(path, value, key, monkeypatch):
    monkeypatch.chdir(ROOT)  # results paths are relative to the project folder
    with pytest.raises(ConfigError) as e:
        validate(broken(path, value), "small.yaml", root=ROOT)
    assert f"key '{key}'" in str(e.value), str(e.value)


def test_enough_bad_configs():
    assert len(BAD) >= 45


def test_good_results_folders_are_accepted(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    for results in ("results", "results/small", "../elsewhere-results", str(tmp_path)):
        assert validate(broken("results", results), root=ROOT)["results"] == results


# A handful through the real Snakemake CLI: refused while parsing, no job, no results/.
DRY = [
    ("simulation.episode_s", NAN, "simulation.episode_s"),
    ("advancement.window_s", NAN, "advancement.window_s"),
    ("simulation.test_seeds", [1, 1], "simulation.test_seeds"),
    ("plan.min_distance_m", 5.0, "plan.min_distance_m"),
    ("results", "..", "results"),
    ("results", "tests/maps", "results"),
]


def test_snakemake_refuses_bad_configs_at_parse_time(tmp_path):
    work = copy_project(tmp_path)
    for i, (path, value, key) in enumerate(DRY):
        bad = work / f"bad{i}.yaml"
        bad.write_text(yaml.safe_dump(broken(path, value)))  # NaN is written .nan
        res = snakemake(work, "-n", "--cores", "1", "--configfile", bad.name)
        out = res.stdout + res.stderr
        assert res.returncode != 0, (path, out[-2000:])
        assert f"key '{key}'" in out, (path, out[-2000:])
        assert "invalid configuration" in out and "Job stats" not in out, out[-2000:]
    assert not (work / "results").exists() and not (tmp_path.parent / "results").exists()


def test_test_seeds_of_a_map_that_is_not_a_test_map_are_refused(tmp_path):
    """A mapping simulation.test_seeds names test maps: a training map, or a typo, would
    leave the test map it meant at its default runs without a word."""
    work = copy_project(tmp_path)
    for name in ("small_bumps", "small_tset"):
        (work / "bad.yaml").write_text(
            yaml.safe_dump(broken("simulation.test_seeds", {"small_test": [0], name: [0, 1]}))
        )
        res = snakemake(work, "-n", "--cores", "1", "--configfile", "bad.yaml")
        out = res.stdout + res.stderr
        assert res.returncode != 0 and "Job stats" not in out, out[-2000:]
        assert f"key 'simulation.test_seeds.{name}': '{name}' is not a test map" in out, out


def test_nested_command_line_numbers_are_numbers(tmp_path):
    """Snakemake reads nested --config values as strings ('3'); they count as numbers."""
    work = copy_project(tmp_path)
    args = ("-n", "--cores", "1", "--configfile", "tests/configs/small.yaml", "--config")
    ok = snakemake(work, *args, "train={epochs: 3, lr: 0.01}", "plan={max_distance_m: 4.5}")
    assert ok.returncode == 0, ok.stderr[-2000:]
    assert "This was a dry-run" in ok.stdout + ok.stderr
    bad = snakemake(work, *args, "train={epochs: 0}")
    out = bad.stdout + bad.stderr
    assert bad.returncode != 0
    # Refused for its value, as from a config file, not as "'0' is not of type 'integer'".
    assert "key 'train.epochs': 0 is less than the minimum of 1" in out, out[-2000:]
