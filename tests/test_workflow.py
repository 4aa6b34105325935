"""The whole DAG through the real Snakemake CLI on the small config."""

from __future__ import annotations

import json
import re
import shutil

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


def test_mlflow_store_holds_test_auc(small_study):
    import mlflow

    db = small_study / "results/small/mlflow.db"
    assert db.exists()
    mlflow.set_tracking_uri(f"sqlite:///{db}")
    exp = mlflow.get_experiment_by_name("krock-traversability")
    runs = mlflow.search_runs([exp.experiment_id], output_format="list")
    selected = json.loads((small_study / "results/small/models/selected.json").read_text())
    by_id = {r.info.run_id: r for r in runs}
    auc = by_id[selected["run_id"]].data.metrics["test_auc_small_test"]
    evaluation = json.loads((small_study / "results/small/evaluation/small_test.json").read_text())
    assert auc == pytest.approx(evaluation["auc"]) and 0.0 <= auc <= 1.0
    # One child run per sweep point, under the study run, which holds the mean test AUC.
    points = [r for r in runs if r.data.tags.get("krocktrav.role") == "sweep-point"]
    assert len(points) == 2
    study = json.loads((small_study / "results/small/mlflow/study.json").read_text())
    assert all(p.data.tags["mlflow.parentRunId"] == study["study_run_id"] for p in points)
    summary = pd.read_csv(small_study / "results/small/evaluation/summary.csv")
    assert summary["map"].tolist() == ["small_test"]
    assert by_id[study["study_run_id"]].data.metrics["test_auc_mean"] == pytest.approx(auc)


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
    # Everything that reads the selected model follows: evaluation, Grad-CAM, the probe.
    after_model = {"evaluate", "evaluation_summary", "explain", "probe", "probe_agreement"}
    assert set(planned) == {"train", "select", "all"} | after_model, planned
    assert planned["train"] == 2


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
    time.sleep(4)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()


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
