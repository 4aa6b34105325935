"""The whole DAG through the real Snakemake CLI on the small config."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import LOG_COLUMNS, copy_project, snakemake

SMALL = "tests/configs/small.yaml"


def test_mcap_reads_back(small_study):
    from mcap.reader import make_reader

    path = small_study / "results/small/sim/small_bumps/seed0.mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        schemas = {s.name for s in summary.schemas.values()}
        topics = {
            c.topic: summary.statistics.channel_message_counts[c.id]
            for c in summary.channels.values()
        }
        meta = {m.name: json.loads(m.metadata["json"]) for m in reader.iter_metadata()}
    assert "foxglove.PoseInFrame" in schemas
    cfg = yaml.safe_load((small_study / SMALL).read_text())["simulation"]
    # 50 Hz of simulated time: at most episodes x (T x 50 + 1) poses, episodes may end early.
    assert 0 < topics["/krock/pose"] <= cfg["episodes_per_job"] * (cfg["episode_s"] * 50 + 1)
    assert topics["/krock/joints"] == topics["/krock/pose"]
    assert meta["job"]["map"] == "small_bumps" and meta["job"]["seed"] == 0
    assert len(meta["episodes"]) == cfg["episodes_per_job"]
    assert {"physics", "robot"} <= set(meta)


def test_parquet_has_documented_columns(small_study):
    logs = pd.read_parquet(small_study / "results/small/poses/small_bumps/seed0.parquet")
    assert set(LOG_COLUMNS) <= set(logs.columns)
    assert any(c.startswith("q_") for c in logs.columns)
    assert logs["t"].dtype == np.float64 and logs["episode"].dtype == np.int32
    # Poses every 1/50 s of simulated time within each episode.
    dt = logs.groupby("episode")["t"].diff().dropna()
    assert np.allclose(dt, 0.02)
    adv = pd.read_parquet(small_study / "results/small/advancement/small_bumps/seed0.parquet")
    assert "advancement" in adv and adv["advancement"].notna().all()
    assert (adv["t"] >= 1.0).all()  # the settle period is cleaned away


def test_mlflow_store_as_its_users_expect(small_study):
    """Training view, one study run with its sweep points, logged models with signatures,
    datasets as inputs, the selected model registered, evaluation in runs of its own, every
    artifact under the results folder."""
    import mlflow
    from mlflow import MlflowClient

    res = small_study / "results/small"
    study = json.loads((res / "mlflow/study.json").read_text())
    assert study["tracking_uri"] is None  # the store is found beside study.json
    mlflow.set_tracking_uri(f"sqlite:///{res / 'mlflow.db'}")
    client = MlflowClient()
    exp = client.get_experiment(study["experiment_id"])
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    assert exp.artifact_location == (res / "mlartifacts").resolve().as_uri()
    runs = mlflow.search_runs([exp.experiment_id], output_format="list")
    by_role = {}
    for r in runs:
        by_role.setdefault(r.data.tags.get("krocktrav.role"), []).append(r)
    assert len(by_role["study"]) == 1
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == study["study_run_id"]]
    assert {r.data.tags["krocktrav.role"] for r in children} == {
        "sweep-point",
        "learning-curve",
        "ensemble-member",
        "held-out",
        "selection",
        "evaluation",
        "evaluation-summary",
        "oracle",
        "plan-tuning",
        "plan-benchmark",
    }
    points = by_role["sweep-point"]
    assert sorted(r.data.tags["krocktrav.name"] for r in points) == ["p0", "p1", "p2"]
    selected = json.loads((res / "models/selected.json").read_text())
    for r in points:
        assert r.info.status == "FINISHED" and "best_val_auc" in r.data.metrics
        assert not any(k.startswith("test_") for k in r.data.metrics)  # training runs stay
        assert {i.dataset.name for i in r.inputs.dataset_inputs} == {"train", "validation"}
        assert "krocktrav.code_sha256" in r.data.tags
        assert r.info.artifact_uri.startswith((res / "mlartifacts").resolve().as_uri())
    # Every point's model in MLflow's own flavour, with a signature; the selected registered.
    logged = client.search_logged_models([exp.experiment_id])
    flavours = {}
    for m in logged:
        model = mlflow.models.get_model_info(m.model_uri)
        assert model.signature is not None
        flavours[m.source_run_id] = set(model.flavors)
    # 3 points, the learning-curve model, ensemble member 1 and the held-out model.
    assert len(flavours) == 6
    model_of = {r.info.run_id: r.data.tags.get("krocktrav.model") for r in runs}
    for run_id, f in flavours.items():
        assert ("sklearn" if model_of[run_id] == "hog_rf" else "pytorch") in f
    version = client.get_model_version(study["registered_model"], selected["registered"]["version"])
    assert selected["model_id"] in version.source
    # The evaluation run of the test map holds the selected model's test metrics.
    (ev,) = by_role["evaluation"]
    evaluation = json.loads((res / "evaluation/small_test.json").read_text())
    assert ev.data.metrics["test_auc"] == pytest.approx(evaluation["auc"])
    assert evaluation["models"][selected["point"]]["selected"]
    (summary_run,) = by_role["evaluation-summary"]
    summary = json.loads((res / "evaluation/summary.json").read_text())
    assert summary_run.data.metrics["test_auc_mean"] == pytest.approx(summary["test_auc_mean"])
    assert not (small_study / "mlruns").exists()


def test_evaluation_tables_and_predictions(small_study):
    """Every model on the test map, predictions to recompute any figure, the learning curve."""
    from krocktrav.learn import metrics

    res = small_study / "results/small"
    evaluation = json.loads((res / "evaluation/small_test.json").read_text())
    assert set(evaluation["models"]) == {"p0", "p1", "p2", "lc30", "ens1", "ensemble"}
    preds = pd.read_parquet(res / "evaluation/small_test.predictions.parquet")
    assert {"map", "index", "seed", "episode", "probability", "label", "model"} <= set(preds)
    for name, m in evaluation["models"].items():
        g = preds[preds["model"] == name]
        assert len(g) == evaluation["samples"]
        assert metrics.auc(g["label"], g["probability"]) == pytest.approx(m["auc"], nan_ok=True)
        for k in ("average_precision", "f1", "ece", "ece_before", "auc_lo", "auc_hi", "tp"):
            assert k in m
    table = pd.read_csv(res / "evaluation/models.csv")
    assert len(table) == 6 and table["selected"].sum() == 1
    # The ensemble: the mean of the selected model's and ens1's calibrated probabilities,
    # their spread the standard deviation; its test means in the summary.
    by = {n: g["probability"].to_numpy() for n, g in preds.groupby("model")}
    point = json.loads((res / "models/selected.json").read_text())["point"]
    members = np.stack([by[point], by["ens1"]])
    assert np.allclose(by["ensemble"], members.mean(axis=0))
    spread = preds.loc[preds["model"] == "ensemble", "spread"].to_numpy()
    assert np.allclose(spread, members.std(axis=0)) and spread.max() > 0
    assert preds.loc[preds["model"] != "ensemble", "spread"].isna().all()
    ens = evaluation["models"]["ensemble"]
    assert ens["members"] == 2 and ens["spread_mean"] == pytest.approx(spread.mean())
    summary = json.loads((res / "evaluation/summary.json").read_text())
    assert summary["ensemble_members"] == 2
    assert summary["ensemble_test_auc_mean"] == pytest.approx(ens["auc"])
    assert {"val_auc", "test_auc_mean", "test_auc_mean_lo", "test_maps_in_mean"} <= set(table)
    # Every other model minus the selected one, paired, in the summary (and so in MLflow).
    for _, r in table[~table["selected"]].iterrows():
        key = f"test_auc_minus_selected_{r['model_name']}"
        assert summary[key] == pytest.approx(r["paired_auc_minus_selected"], nan_ok=True)
        assert summary[f"{key}_lo"] <= summary[f"{key}_hi"], key
    curve = pd.read_csv(res / "evaluation/learning_curve.csv")
    assert curve["fraction"].tolist() == [0.3, 1.0]
    assert curve["train_samples"].iloc[0] < curve["train_samples"].iloc[1]
    assert (res / "evaluation/learning_curve.png").stat().st_size > 0
    log = (res / "logs/train/p0.log").read_text()
    assert log.count("val AUC") >= 3 and "samples/s" in log  # one line per epoch


def test_the_maps_carry_the_ensembles_spread(small_study):
    """travmap.model is the selected model, so its maps hold the spread of it and ens1:
    unknown where the map is, zero nowhere it matters, recorded in the sidecar."""
    from krocktrav.use import oriented_maps

    for name in ("small_test", "small_dem"):
        folder = small_study / "results/small/travmap" / name
        maps = oriented_maps.load_dir(folder, with_spread=True)
        assert maps.spread is not None and maps.spread.shape == maps.probs.shape
        assert np.array_equal(np.isnan(maps.spread), np.isnan(maps.probs))
        assert np.nanmax(maps.spread) > 0 and np.nanmin(maps.spread) >= 0
        assert maps.info["spread"]["members"] == 2
        assert maps.info["spread"]["models"][1].endswith("models/ens1/model.pt")
        assert (folder / "spread.png").stat().st_size > 0


def test_the_oracle_replays_the_campaign_and_scores_the_network(small_study):
    """The oracle stage of the small study: every sampled pose replayed to the bit, its
    repeats labelled, and a summary whose figures recompute from the table and the
    network's predictions, logged to MLflow."""
    import mlflow

    from krocktrav.learn import ceiling

    res = small_study / "results/small"
    table = pd.read_parquet(res / "oracle/small_test.parquet")
    assert len(table) == 6 * 2 and (table["replay_error_m"] == 0.0).all()
    assert set(table["episode"]) <= {0, 1} and set(table["protocol"]) == {"walking"}
    test = pd.read_parquet(res / "dataset/test_small_test.parquet").set_index("index")
    first = table.groupby("index").first()
    assert (first["campaign_label"] == test.loc[first.index, "label"]).all()
    summary = pd.read_csv(res / "oracle/summary.csv")
    assert summary["map"].tolist() == ["small_test", "all"]
    labels = table.sort_values(["index", "repeat"])["label"].to_numpy().reshape(-1, 2)
    assert summary["repeatability"].iloc[0] == pytest.approx(ceiling.repeatability(labels))
    head = json.loads((res / "oracle/summary.json").read_text())
    assert head["point"] == json.loads((res / "models/selected.json").read_text())["point"]
    assert (res / "oracle/ceiling.png").stat().st_size > 0
    study = json.loads((res / "mlflow/study.json").read_text())
    mlflow.set_tracking_uri(f"sqlite:///{res / 'mlflow.db'}")
    (run,) = mlflow.search_runs(
        [study["experiment_id"]], "tags.`krocktrav.role` = 'oracle'", output_format="list"
    )
    assert run.data.metrics["small_test.repeatability"] == pytest.approx(
        summary["repeatability"].iloc[0]
    )


def _planned(out: str) -> dict[str, int]:
    """Rule -> job count from the 'Job stats' table of `snakemake -n`."""
    table = out.split("Job stats:")[1].split("total")[0]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", table, re.M)}


@pytest.fixture
def rerun_copy(small_study, tmp_path):
    """A copy of the completed small study (results and Snakemake metadata included)."""
    dest = tmp_path / "copy"
    shutil.copytree(small_study, dest, symlinks=True)
    return dest


def _dry_run_with(work, change: dict) -> dict[str, int]:
    cfg = yaml.safe_load((work / SMALL).read_text())
    for section, values in change.items():
        cfg.setdefault(section, {}).update(values)
    (work / "changed.yaml").write_text(yaml.safe_dump(cfg))
    res = snakemake(work, "-n", "--cores", "2", "--configfile", "changed.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    return _planned(res.stdout + res.stderr)


def test_completed_study_plans_nothing(rerun_copy):
    res = snakemake(rerun_copy, "-n", "--cores", "2", "--configfile", SMALL)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "Nothing to be done" in res.stdout + res.stderr


def test_training_change_plans_only_training_and_evaluation(rerun_copy):
    planned = _dry_run_with(rerun_copy, {"train": {"epochs": 3}})
    # Everything that reads the selected model follows: evaluation, maps, Grad-CAM, probe,
    # the network's tuning walks and threshold, and the walks on the network's maps (the
    # terrain and straight ones stay).
    # The oracle's re-simulations read no model: only its summary follows.
    after_model = {"evaluate", "evaluation_summary", "oracle_summary", "travmap", "explain"}
    after_model |= {"probe"}
    after_model |= {"plan_tune_walks", "plan_tune", "navigate", "plan_summary"}
    after_model |= {"plan_figure", "plan_gif"}
    # The model held out from the tuning maps and its maps of them (plan.tune.holdout).
    after_model |= {"holdout_model", "holdout_travmap"}
    assert (
        set(planned)
        == {"train", "select", "learning_curve", "ensemble_member", "probe_agreement", "all"}
        | after_model
    ), planned
    assert planned["train"] == 2  # the baseline has no epochs: it stays
    assert planned["navigate"] == 2 and planned["plan_tune"] == 1  # network, network_open


def test_tuning_maps_come_from_a_model_that_never_saw_them(small_study):
    """plan.tune.holdout: the network's maps the planner is tuned on are of the maps'
    configuration trained without the tuning maps (small_bumps), read by the tuning walks."""
    res = small_study / "results/small"
    held = json.loads((res / "models/holdout/metrics.json").read_text())
    base = json.loads((res / "models/selected.json").read_text())
    assert held["excluded_maps"] == ["small_bumps"]
    assert held["hyperparameters"] == base["hyperparameters"]
    plans = json.loads((res / "plan/tune/small_bumps/network/plans.json").read_text())
    assert plans["maps"]["file"].endswith("plan/tune/small_bumps/holdout_maps/headings.npy")
    assert not (res / "travmap/small_bumps").exists()  # the maps' model maps no tuning map


def test_tuning_on_the_maps_model_plans_its_maps_instead(rerun_copy):
    tune = {"maps": ["small_bumps"], "pairs_per_map": 2, "failure_m": [20.0], "holdout": False}
    planned = _dry_run_with(rerun_copy, {"plan": {"tune": tune}})
    assert planned["travmap"] == 1 and planned["plan_tune_walks"] == 1, planned  # small_bumps
    assert not {"holdout_model", "holdout_travmap", "train"} & set(planned), planned


def test_adding_a_test_map_plans_only_that_maps_jobs(rerun_copy):
    shutil.copy(rerun_copy / "tests/maps/small_test.yaml", rerun_copy / "tests/maps/small_new.yaml")
    planned = _dry_run_with(rerun_copy, {"maps": {"test": ["small_test", "small_new"]}})
    assert planned["evaluate"] == 1 and planned["evaluation_summary"] == 1, planned
    assert not {"train", "select", "learning_curve", "mlflow_init", "dataset", "probe"} & set(
        planned
    )


def test_more_test_seeds_simulate_only_the_test_maps(rerun_copy):
    """simulation.test_seeds adds runs to the test maps: their new simulations and what
    reads them (patches, test set, evaluation, ...); no other simulation, no training, no
    traversability map and no navigation."""
    planned = _dry_run_with(rerun_copy, {"simulation": {"test_seeds": [0, 1, 2, 3]}})
    assert planned["simulate"] == 1 and planned["poses"] == 1, planned  # small_test seed 3
    assert planned["evaluate"] == 1 and planned["test_set"] == 1, planned
    assert not {"train", "select", "calibrate", "dataset", "mlflow_init"} & set(planned)
    # The maps read the model and the terrain, not the runs: no map is redrawn and no
    # navigation walked again (a test map's geometry.json is rewritten with its patches).
    assert not {"travmap", "navigate", "plan_tune_walks"} & set(planned), planned


def test_sized_test_sets_add_the_jobs_each_test_map_needs(rerun_copy):
    """`krocktrav size-test-sets` writes the overlay whose test seeds narrow each test
    map's AUC interval to a half width: from the study's own interval, half of it needs
    four times the runs; a dry run with the overlay plans those simulations and what
    reads them, nothing else."""
    summary = rerun_copy / "results/small/evaluation/summary.csv"
    row = pd.read_csv(summary).set_index("map").loc["small_test"]
    half = (row["auc_hi"] - row["auc_lo"]) / 2
    assert 0 < half < 0.5, row
    exe = [sys.executable, "-m", "krocktrav", "size-test-sets", "--summary", str(summary)]
    args = ["--config", SMALL, "--half-width", str(half / 2), "--out", "sized.yaml"]
    res = subprocess.run(exe + args, cwd=rerun_copy, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[-2000:]
    overlay = yaml.safe_load((rerun_copy / "sized.yaml").read_text())
    seeds = overlay["simulation"]["test_seeds"]["small_test"]
    assert seeds[:3] == [0, 1, 2] and len(seeds) == 12, seeds  # its 3 jobs kept, x 4
    res = snakemake(rerun_copy, "-n", "--cores", "2", "--configfile", SMALL, "sized.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    planned = _planned(res.stdout + res.stderr)
    assert planned["simulate"] == 9 and planned["poses"] == 9, planned
    assert planned["evaluate"] == 1 and planned["test_set"] == 1, planned
    assert not {"train", "select", "travmap", "navigate", "plan_tune_walks"} & set(planned)


def test_the_sized_test_sets_table_counts_the_jobs_the_overlay_ran(small_study, tmp_path):
    """benchmarks/sized_test_sets.py compares a study's results before and after an
    overlay: a benchmark file the overlay rewrote (or wrote) is one of its jobs, an
    unchanged one is not."""
    from conftest import ROOT

    sys.path.insert(0, str(ROOT / "benchmarks"))
    import sized_test_sets as test_sets

    base = small_study / "results/small"
    sized = tmp_path / "sized"
    for part in ("evaluation", "benchmarks"):
        shutil.copytree(base / part, sized / part)
    assert "0 jobs, 0 CPU-s" in test_sets.table(base, sized)
    sim = sorted((sized / "benchmarks/simulate").rglob("*.tsv"))[0]
    lines = sim.read_text().splitlines()
    cols = lines[0].split("\t")
    rec = lines[1].split("\t")
    rec[cols.index("cpu_time")] = "12.5"
    sim.write_text("\n".join([lines[0], "\t".join(rec)]) + "\n")
    shutil.copy(sim, sim.with_name("seed99.tsv"))
    text = test_sets.table(base, sized)
    assert "2 jobs, 25 CPU-s: simulate 2 (25)." in text, text
    row = pd.read_csv(base / "evaluation/summary.csv").iloc[0]
    assert f"| {row['map']} | {row['runs']} | {row['auc']:.3f} [" in text, text


def test_more_calibration_seeds_rerun_calibration_not_the_campaign(rerun_copy):
    """A calibration seed more: its simulation, the calibration and everything that reads
    the calibration (the labels, hence training); no other map is simulated again."""
    planned = _dry_run_with(rerun_copy, {"simulation": {"calibration_seeds": [0, 1]}})
    assert planned["simulate"] == 1 and planned["calibrate"] == 1, planned
    assert {"patches", "dataset", "train"} <= set(planned), planned


def test_a_second_round_simulates_only_the_training_maps_new_seed(rerun_copy):
    """second_round.seeds adds a seed to the training maps only: their simulations, their
    patches and training, no test map's simulation or patches; the patch geometry (rule
    footprint) stays the first round's. Drawn where a model is uncertain: one acquisition
    map per training map by that model first."""
    planned = _dry_run_with(rerun_copy, {"second_round": {"seeds": [5], "spawn": "random"}})
    assert planned["simulate"] == 2 and planned["patches"] == 2, planned  # bumps, steps
    assert {"dataset", "train", "evaluate"} <= set(planned), planned
    assert not {"footprint", "calibrate", "acquisition"} & set(planned), planned
    # The first round's model, kept out of this study's models (which the round retrains).
    model = "round1.pt"
    shutil.copy(rerun_copy / "results/small/models/p0/model.pt", rerun_copy / model)
    planned = _dry_run_with(
        rerun_copy, {"second_round": {"seeds": [5], "spawn": "uncertain", "model": model}}
    )
    assert planned["acquisition"] == 2 and planned["simulate"] == 2, planned
    assert "footprint" not in planned, planned


def test_a_second_round_draws_its_spawns_where_the_first_model_is_uncertain(rerun_copy):
    """The real jobs: the first round's model maps a training map, and the new seed's
    episodes start where those maps are least sure."""
    from mcap.reader import make_reader

    from krocktrav.sim import second_round
    from krocktrav.use import oriented_maps

    model = "round1.pt"  # the first round's model, kept out of this study's models
    shutil.copy(rerun_copy / "results/small/models/p0/model.pt", rerun_copy / model)
    cfg = yaml.safe_load((rerun_copy / SMALL).read_text())
    cfg["second_round"] = {"seeds": [5], "model": model, "top_fraction": 0.1}
    (rerun_copy / "second.yaml").write_text(yaml.safe_dump(cfg))
    target = "results/small/sim/small_bumps/seed5.mcap"
    res = snakemake(rerun_copy, target, "--cores", "2", "--configfile", "second.yaml")
    assert res.returncode == 0, res.stderr[-3000:]
    with open(rerun_copy / target, "rb") as f:
        meta = {m.name: json.loads(m.metadata["json"]) for m in make_reader(f).iter_metadata()}
    maps = oriented_maps.load_dir(rerun_copy / "results/small/second_round/small_bumps")
    assert maps.info["model"]["file"] == model
    job = meta["job"]
    assert job["spawn"] == "uncertain" and job["second_round"]["model"]["file"] == model
    starts = np.array([[e["x"], e["y"], e["yaw"]] for e in meta["episodes"]])
    score = second_round.path_uncertainty(maps, job["second_round"]["ahead_m"])
    r, c = maps.cell(starts[:, 0], starts[:, 1])
    at = score[maps.heading_index(starts[:, 2]), r, c]
    assert np.nanmin(at) >= np.nanquantile(score, 0.85), (at, np.nanquantile(score, 0.9))


def test_window_change_plans_advancement_and_downstream(rerun_copy):
    planned = _dry_run_with(rerun_copy, {"advancement": {"window_s": 1.0}})
    assert {"advancement", "calibrate", "patches", "dataset", "train"} <= set(planned), planned
    assert not {"simulate", "poses", "terrain"} & set(planned), planned


def test_lint_is_clean(tmp_path):
    work = copy_project(tmp_path)
    res = snakemake(work, "--lint", "--configfile", SMALL)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "Lints for" not in res.stdout + res.stderr


def test_interrupted_job_leaves_no_complete_looking_file(small_study, tmp_path):
    """A simulation killed half-way leaves only a .part temporary, never the MCAP."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "job.mcap"
    cfg = yaml.safe_load((small_study / SMALL).read_text())
    cfg["simulation"].update(episodes_per_job=50, episode_s=10.0)
    from krocktrav.config import validate

    full = validate({**yaml.safe_load((small_study / "config.yaml").read_text()), **cfg})
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "krocktrav",
            "simulate",
            "--config",
            json.dumps(full),
            "--map",
            "small_bumps",
            "--heightmap",
            str(small_study / "results/small/terrain/small_bumps.npy"),
            "--seed",
            "0",
            "--out",
            str(out),
        ],
        cwd=small_study,
    )
    # Kill it only once it is writing: its temporary is there and it is still running.
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".job.mcap.*.part")):
        assert proc.poll() is None, f"the job ended by itself (exit {proc.returncode})"
        assert time.monotonic() < deadline, "the job wrote no temporary in 120 s"
        time.sleep(0.1)
    time.sleep(1.0)  # some episodes into the file
    proc.send_signal(signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the job finished before the kill"
    assert not out.exists()
    assert [f.name for f in tmp_path.iterdir()] == [f.name for f in tmp_path.glob("*.part")]


def test_killed_campaign_finishes_with_rerun_incomplete(tmp_path):
    """Kill Snakemake and its jobs mid-campaign: no MCAP that looks complete is corrupt,
    and `--rerun-incomplete` finishes the campaign."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from krocktrav.data.poses import read_mcap

    work = copy_project(tmp_path)
    cfg = yaml.safe_load((work / SMALL).read_text())
    cfg["simulation"].update(seeds=[0, 1, 2], episodes_per_job=4, episode_s=6.0)
    (work / "long.yaml").write_text(yaml.safe_dump(cfg))
    targets = [
        f"results/small/sim/{m}/seed{s}.mcap"
        for m in ("small_bumps", "small_steps")
        for s in (0, 1, 2)
    ]
    cmd = [sys.executable, "-m", "snakemake", *targets, "--cores", "2", "--configfile", "long.yaml"]
    proc = subprocess.Popen(
        cmd, cwd=work, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 120
    while time.time() < deadline and not any((work / t).exists() for t in targets):
        time.sleep(0.2)
    time.sleep(1.0)  # now some jobs are half-way
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = [t for t in targets if (work / t).exists()]
    assert 0 < len(done) < len(targets), "kill came too early or too late to test anything"
    for t in done:
        read_mcap(work / t)  # every file that exists is whole
    # A killed Snakemake leaves its lock behind: the documented recovery is --unlock first.
    assert snakemake(work, "--unlock", "--configfile", "long.yaml").returncode == 0
    res = snakemake(
        work, *targets, "--cores", "2", "--configfile", "long.yaml", "--rerun-incomplete"
    )
    assert res.returncode == 0, res.stderr[-3000:]
    for t in targets:
        df, meta = read_mcap(work / t)
        assert len(meta["episodes"]) == 4


EVIL_NAMES = [
    "evil$(touch X).yaml",
    "evil`touch X`.yaml",
    "evil|touch X|.yaml",
    "evil&touch X&.yaml",
    "ev il.yaml",
    "...yaml",
]


def test_map_names_that_could_reach_a_shell_are_refused(tmp_path):
    """A spec whose file name is not a safe map name stops the workflow at parse time,
    naming the file; nothing in the name is ever run."""
    work = copy_project(tmp_path)
    flat = (work / "tests/maps/small_flat.yaml").read_text()
    for name in EVIL_NAMES:
        spec = work / "tests/maps" / name
        spec.write_text(flat)
        res = snakemake(work, "results/small/terrain/small_flat.npy", "-c1", "--configfile", SMALL)
        spec.unlink()
        out = res.stdout + res.stderr
        assert res.returncode != 0 and name in out and "must match" in out, out[-2000:]
        assert not (work / "X").exists() and not (work / "tests/maps/X").exists()


def test_result_tables_are_written_from_the_study(small_study, tmp_path):
    """benchmarks/readme_tables.py fills marked tables of a Markdown file from a finished
    study's results, and leaves the rest of the file as it was."""
    import subprocess
    import sys

    from conftest import ROOT

    doc = tmp_path / "doc.md"
    doc.write_text(
        "intro\n<!-- table:maps -->\nstale\n<!-- /table:maps -->\nmiddle\n"
        "<!-- table:navigation -->\n<!-- /table:navigation -->\n"
        "<!-- table:models -->\n<!-- /table:models -->\nend\n"
    )
    res = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks/readme_tables.py"),
            "--results",
            str(small_study / "results/small"),
            "--figures",
            str(tmp_path / "img"),
            str(doc),
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    text = doc.read_text()
    assert "stale" not in text and text.startswith("intro\n") and text.endswith("end\n")
    # The docs' figures are byte copies of the study's; one it lacks is named, not copied.
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from readme_tables import FIGURES

    for name, rel in FIGURES.items():
        src, dst = small_study / "results/small" / rel, tmp_path / "img" / name
        if src.is_file():
            assert dst.read_bytes() == src.read_bytes(), name
        else:
            assert not dst.exists() and f"{src}: missing, not copied" in res.stderr, name
    assert any((tmp_path / "img" / n).exists() for n in FIGURES), res.stdout
    summary = pd.read_csv(small_study / "results/small/evaluation/summary.csv")
    row = summary.iloc[0]
    assert f"| {row['map']} | {row['runs']} | {row['samples']} |" in text
    plan = json.loads((small_study / "results/small/plan/summary.json").read_text())
    assert f"{plan['pairs']} pairs:" in text and "| network | all |" in text
    # Every model beside the selected one, minus it with the paired interval.
    models = pd.read_csv(small_study / "results/small/evaluation/models.csv")
    other = models[~models["selected"]].iloc[0]
    d, lo, hi = (other[f"paired_auc_minus_selected{k}"] for k in ("", "_lo", "_hi"))
    assert lo <= d <= hi and "| minus selected [95%] |" in text
    block = text.split("<!-- table:models -->")[1].split("<!-- /table:models -->")[0]
    rows = [line for line in block.splitlines() if re.search(r"\d \[[-+]?\d", line)]
    assert len(rows) == len(models), rows


def test_doc_figures_are_written_from_the_study(small_study, tmp_path):
    """The docs' figures (benchmarks/doc_tables.py) come from the study's files: the patch
    size and reach, the steady start, the test-set sizes, the validation comparison."""
    import subprocess
    import sys

    from conftest import ROOT

    names = ["footprint", "steady", "heading", "spawns", "test_sets", "onepass", "validation"]
    names += ["probe", "cost"]
    doc = tmp_path / "doc.md"
    doc.write_text("".join(f"<!-- table:{n} -->\nstale\n<!-- /table:{n} -->\n" for n in names))
    results = small_study / "results/small"
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/readme_tables.py"), "--results", str(results)]
        + ["--startup-repeats", "1", str(doc)],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    text = doc.read_text()
    assert "stale" not in text and all(f"<!-- /table:{n} -->" in text for n in names)
    cal = json.loads((results / "calibration.json").read_text())
    geo = json.loads((results / "dataset/geometry.json").read_text())
    assert f"**{geo['pixels']} x {geo['pixels']} px**" in text
    assert f"{cal['footprint']['behind_m']:.3f} m** behind" in text
    assert f"steady start is **{cal['steady_start_s']:.2f} s**" in text
    assert f"calibration map `{cal['map']}`" in text
    summary = pd.read_csv(results / "evaluation/summary.csv")
    for _, r in summary[~summary["single_class"]].iterrows():
        half = (r["auc_hi"] - r["auc_lo"]) / 2
        assert f"| {r['map']} | {r['runs']} | {r['auc']:.3f} " in text
        assert f"| +-{half:.3f} |" in text
    # No map of the small study spawns flat, its sweep has no one-pass network, and the
    # by-maps overlay was not run: each says so rather than printing nothing.
    assert "No map of this study spawns on flat ground." in text
    assert "no one-pass network" in text and "| (not run) |" in text
    card = json.loads((results / "dataset/card.json").read_text())
    assert f"| {card['splits']['train']['samples']:,} |" in text
    agreement = json.loads((results / "probe/agreement.json").read_text())
    assert f"They agree on **{agreement['agree']} of the {agreement['cells']} cells**" in text
    jobs = len(list((results / "benchmarks").rglob("*.tsv")))
    assert f" CPU-s in {jobs} jobs: simulation " in text and "not timed" in text
    assert "start-up" in text and "a floor of " in text


def test_the_fresh_clone_record_holds_the_study_cpu(tmp_path):
    """benchmarks/fresh_clone.sh hands bash's `times` before and after the study to the
    record: the study's whole CPU is the growth of user plus system time."""
    import subprocess
    import sys

    from conftest import ROOT

    args = ["--install-s", "100", "--study-s", "1300", "--load-before", "0.05"]
    args += ["--cpu-before", "0m1.500s 0m0.250s", "--cpu-after", "40m10.750s 1m2.000s"]
    args += ["--snakemake-cpu-s", "265.4"]
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/fresh_clone_record.py"), *args]
        + ["--results", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    rec = json.loads((tmp_path / "benchmarks/fresh_clone.json").read_text())
    assert rec["study_cpu_s"] == pytest.approx(2410.75 + 62.0 - 1.75)
    assert rec["snakemake_cpu_s"] == 265.4
    assert rec["study_s"] == 1300 and rec["install_s"] == 100
    # A rerun of the tests alone updates their figures and keeps the study's.
    tests = ["--tests-s", "700", "--tests-rc", "0", "--tests-line", "== 9 passed in 1s =="]
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/fresh_clone_record.py"), "--update", *tests]
        + ["--tests-commit", "abc1234", "--results", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    again = json.loads((tmp_path / "benchmarks/fresh_clone.json").read_text())
    assert again == rec | {
        "tests_s": 700,
        "tests_rc": 0,
        "tests_line": "9 passed in 1s",
        "tests_commit": "abc1234",
    }
    bad = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/fresh_clone_record.py"), *args[:6]]
        + ["--cpu-before", "soon", "--cpu-after", "later", "--results", str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert bad.returncode != 0 and "not a line of bash's `times`" in bad.stderr


def test_own_cpu_records_the_cpu_of_the_script_it_runs_without_its_children(tmp_path):
    """benchmarks/own_cpu.py, which fresh_clone.sh puts around the study's Snakemake: the
    script's own CPU is recorded at its exit (sys.exit included); a child's is not."""
    import subprocess
    import sys

    from conftest import ROOT

    script = tmp_path / "burn.py"
    script.write_text(
        "import subprocess, sys, time\n"
        "t = time.process_time()\n"
        "while time.process_time() - t < 0.3:\n"
        "    pass\n"
        # A child that burns a second: not the script's own CPU.
        "subprocess.run([sys.executable, '-c', "
        "'import time\\nt = time.process_time()\\nwhile time.process_time() - t < 1: pass'])\n"
        "sys.exit(3)\n"
    )
    out = tmp_path / "cpu"
    res = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/own_cpu.py"), str(out), str(script)],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 3, res.stderr
    assert 0.3 <= float(out.read_text()) < 0.9
