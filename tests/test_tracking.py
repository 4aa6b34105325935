"""The MLflow store of a study: relative paths, copies that stay apart, clear failures."""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

KROCKTRAV = str(Path(sys.executable).parent / "krocktrav")


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens once the socket is closed


def _init(results: Path, cfg: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [KROCKTRAV, "mlflow-init", "--config", json.dumps(cfg or {"mlflow": {}})]
        + ["--train-maps", "a", "b", "--out", str(results / "mlflow/study.json")],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_unreachable_server_fails_at_once_naming_it_and_keeps_the_study(tmp_path):
    uri = f"http://127.0.0.1:{_closed_port()}"
    study = tmp_path / "results/mlflow/study.json"
    study.parent.mkdir(parents=True)
    study.write_text(json.dumps({"tracking_uri": uri, "experiment_id": "1", "study_run_id": "x"}))
    t0 = time.monotonic()
    res = _init(tmp_path / "results", {"mlflow": {"tracking_uri": uri}})
    took = time.monotonic() - t0
    assert res.returncode == 2, res.stderr[-2000:]
    (line,) = [ln for ln in res.stderr.splitlines() if "error" in ln]
    assert uri in line and "no MLflow tracking server" in line
    assert "Traceback" not in res.stderr
    assert took < 30
    # Any job of the study opens it first: the same error, and study.json stays as it is.
    import pytest

    from krocktrav.learn import tracking

    before = study.read_text()
    with pytest.raises(tracking.TrackingError, match=uri):
        tracking.open_study(str(study))
    assert study.read_text() == before


def test_study_file_is_relative_and_a_copy_writes_only_into_itself(tmp_path):
    import mlflow

    from krocktrav.learn import tracking

    a = tmp_path / "a/results"
    res = _init(a)
    assert res.returncode == 0, res.stderr[-2000:]
    info = json.loads((a / "mlflow/study.json").read_text())
    assert info["tracking_uri"] is None and str(tmp_path) not in json.dumps(info)
    again = _init(a)  # a rerun of mlflow-init finds the same study run
    assert json.loads((a / "mlflow/study.json").read_text())["study_run_id"] == info["study_run_id"]
    assert again.returncode == 0

    b = tmp_path / "b/results"
    shutil.copytree(a, b)
    study = tracking.open_study(str(b / "mlflow/study.json"))
    with tracking.child_run(study, "evaluate x", {"krocktrav.role": "evaluation"}) as run:
        (tmp_path / "note.txt").write_text("hello")
        mlflow.log_artifact(str(tmp_path / "note.txt"))
    assert run.info.artifact_uri.startswith((b / "mlartifacts").as_uri())
    assert list((b / "mlartifacts").rglob("note.txt"))
    assert not (a / "mlartifacts").exists() or not list((a / "mlartifacts").rglob("note.txt"))
    mlflow.set_tracking_uri(f"sqlite:///{a / 'mlflow.db'}")
    assert len(mlflow.search_runs([info["experiment_id"]], output_format="list")) == 1
    exp = mlflow.get_experiment(info["experiment_id"])
    assert exp.artifact_location == (a / "mlartifacts").as_uri()
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"


def test_a_rerun_replaces_its_interrupted_runs_and_keeps_earlier_configurations(tmp_path):
    """A job killed while its run was live leaves it RUNNING: the rerun ends it KILLED. A job
    killed after its run finished but before Snakemake recorded the outputs leaves a
    FINISHED run: the rerun of the same job deletes it (no duplicate). A training run of
    another configuration stays."""
    import mlflow

    from krocktrav.learn import tracking

    results = tmp_path / "results"
    assert _init(results).returncode == 0
    study = tracking.open_study(str(results / "mlflow/study.json"))
    exp, parent = study["experiment_id"], study["study_run_id"]
    client = mlflow.MlflowClient()

    def run(name, key, status):
        tags = {"mlflow.parentRunId": parent} | ({tracking.JOB_KEY: key} if key else {})
        r = client.create_run(exp, run_name=name, tags=tags)
        if status != "RUNNING":
            client.set_terminated(r.info.run_id, status=status)
        return r.info.run_id

    live = run("p0 cnn", "k1", "RUNNING")
    same = run("p0 cnn", "k1", "FINISHED")
    older = run("p0 cnn", "k0", "FINISHED")  # the same point before an lr change
    other = run("p1 cnn", "k1", "FINISHED")
    tracking.replace_earlier_runs(exp, parent, "p0 cnn", "k1")
    assert client.get_run(live).info.status == "KILLED"
    assert client.get_run(live).info.lifecycle_stage == "active"
    assert client.get_run(same).info.lifecycle_stage == "deleted"
    for kept in (older, other):
        assert client.get_run(kept).info.lifecycle_stage == "active"
        assert client.get_run(kept).info.status == "FINISHED"

    # Runs with no key (evaluation, selection, summaries) replace their finished namesake.
    for _ in range(2):
        with tracking.child_run(study, "evaluate x", {"krocktrav.role": "evaluation"}):
            mlflow.log_metric("test_auc", 0.9)
    active = client.search_runs([exp], filter_string="attributes.run_name = 'evaluate x'")
    assert len(active) == 1 and active[0].info.status == "FINISHED"
    history = client.get_metric_history(active[0].info.run_id, "test_auc")
    assert [m.value for m in history] == [0.9]


def test_job_key_ignores_key_order_and_follows_values():
    from krocktrav.learn import tracking

    a = tracking.job_key(name="p0", hp={"lr": 0.001, "model": "cnn"})
    assert a == tracking.job_key(hp={"model": "cnn", "lr": 0.001}, name="p0")
    assert a != tracking.job_key(name="p0", hp={"lr": 0.003, "model": "cnn"})


def test_unreachable_server_stops_the_study_before_its_first_job(tmp_path):
    """Checked when Snakemake starts (onstart), not by mlflow_init after the simulations."""
    from conftest import copy_project, snakemake

    work = copy_project(tmp_path / "work")
    uri = f"http://127.0.0.1:{_closed_port()}"
    (work / "tracking.yaml").write_text(f"mlflow:\n  tracking_uri: {uri}\n  timeout_s: 2\n")
    args = ("--cores", "1", "--configfile", "tests/configs/small.yaml", "tracking.yaml")
    assert snakemake(work, "-n", *args).returncode == 0  # a dry run needs no server
    t0 = time.monotonic()
    res = snakemake(work, *args, timeout=120)
    out = res.stdout + res.stderr
    assert res.returncode != 0
    assert f"mlflow.tracking_uri '{uri}': no MLflow tracking server answered" in out, out[-2000:]
    assert time.monotonic() - t0 < 60
    assert not (work / "results").exists()  # no job ran


def test_training_run_pages_tell_the_truth(tmp_path):
    """A real training run on a SQLite store: the logged model is named after its point,
    carries the kept epoch's validation scores (not the first epoch's), the run holds its
    figures; the registered model loads with mlflow.pyfunc and predicts the network's
    logits from a batch of patches, checked against its signature; the study run gets the
    headline metrics from the evaluation summary."""
    import mlflow
    import numpy as np
    import pandas as pd
    import pytest

    from krocktrav.files import write_npy
    from krocktrav.learn import predictor, selection, summary, train

    rng = np.random.default_rng(0)
    p, n = 33, 480
    x = rng.normal(0, 0.01, (n, p, p)).astype(np.float32)
    y = (rng.random(n) < 0.5).astype(np.int8)
    x[y == 0, :, 24:27] += 0.03 * rng.random((int((y == 0).sum()), 1, 1)).astype(np.float32)
    results = tmp_path / "results"
    d = results / "patches" / "toy"
    d.mkdir(parents=True)
    write_npy(d / "patches.npy", x)
    samples = pd.DataFrame(
        {
            "map": "toy",
            "seed": 0,
            "episode": np.arange(n) // 16,
            "t": np.arange(n) % 16 * 0.1,
            "index": np.arange(n),
            "label": y,
        }
    )
    samples.iloc[:360].to_parquet(results / "train.parquet")
    samples.iloc[360:].to_parquet(results / "validation.parquet")
    (results / "geometry.json").write_text(json.dumps({"pixels": p, "resolution_m": 0.02}))
    assert _init(results).returncode == 0
    study_json = str(results / "mlflow/study.json")
    hp = {
        "model": "cnn",
        "epochs": 4,
        "tail_epochs": 1,
        "tail_lr_factor": 0.01,
        "batch_size": 32,
        "lr": 3e-3,
        "weight_decay": 0.0,
        "seed": 0,
        "patience": None,
        "augment": {"mirror": True, "noise_m": 0.002, "dropout_p": 0.0, "dropout_px": 6},
        "baseline": {"trees": 5, "min_samples_leaf": 1, "cell_px": 8, "orientations": 9},
    }
    out = results / "models" / "p3"
    result = train.run(
        hp,
        "p3",
        1,
        "cpu",
        str(results / "train.parquet"),
        str(results / "validation.parquet"),
        [str(d)],
        str(results / "geometry.json"),
        study_json,
        str(out),
    )
    client = mlflow.MlflowClient()
    model = mlflow.get_logged_model(result["model_id"])
    assert model.name == "p3-cnn"
    on_page = {m.key: m for m in model.metrics}
    assert on_page["val_auc"].value == pytest.approx(result["val_auc"])
    assert on_page["val_auc"].step == result["epoch"]
    history = client.get_metric_history(result["run_id"], "val_auc")
    assert max(h.value for h in history) == pytest.approx(result["val_auc"])
    # The kept epoch is a later one (seeded): the first epoch's score is not on the page.
    assert result["epoch"] > 0 and history[0].value < result["val_auc"]
    artifacts = {a.path for a in client.list_artifacts(result["run_id"], "figures")}
    assert artifacts == {
        "figures/curves.png",
        "figures/confusion_matrix.png",
        "figures/reliability.png",
    }

    chosen = selection.select(
        [str(out / "metrics.json")],
        [str(out / "model.pt")],
        str(results / "models/selected.json"),
        str(results / "models/selected/model.pt"),
        str(results / "models/sweep.csv"),
        study_json,
    )
    reg = chosen["registered"]
    loaded = mlflow.pyfunc.load_model(f"models:/{reg['name']}/{reg['version']}")
    sig = loaded.metadata.signature.inputs.to_dict()[0]
    assert tuple(sig["tensor-spec"]["shape"]) == (-1, 1, p, p)
    batch = x[360:376]
    got = np.asarray(loaded.predict(batch[:, None]))
    ours = predictor.load(out / "model.pt")
    np.testing.assert_allclose(got, ours.logits(batch), atol=1e-5)
    with pytest.raises(Exception, match="shape"):  # the signature refuses a wrong patch size
        loaded.predict(np.zeros((2, 1, p + 2, p + 2), np.float32))

    study = json.loads(Path(study_json).read_text())
    summary.log_headline(
        study,
        {
            "maps": ["a", "b"],
            "selected": "p3",
            "selected_model": "cnn",
            "selected_val_auc": result["val_auc"],
            "test_auc_mean": 0.91,
            "test_auc_mean_lo": 0.85,
            "test_auc_mean_hi": 0.95,
            "test_maps_in_mean": 2,
        },
    )
    run = client.get_run(study["study_run_id"])
    assert run.data.metrics["test_auc_mean"] == 0.91
    assert run.data.metrics["selected_val_auc"] == pytest.approx(result["val_auc"])
    assert run.data.tags["krocktrav.selected"] == "p3 (cnn)"


def _log_same_dataset(uri: str, experiment_id: str, barrier) -> str:
    """One training job's part of the race below: a run that logs the shared dataset."""
    import mlflow
    import pandas as pd

    from krocktrav.learn import datasets

    mlflow.set_tracking_uri(uri)
    data = datasets.dataset(pd.DataFrame({"map": ["a"] * 6, "label": [0, 1] * 3}), "train")
    with mlflow.start_run(experiment_id=experiment_id):
        barrier.wait()  # every job logs at the same moment, as parallel trainings do
        try:
            datasets.log_input(data, "training")
            return "ok"
        except Exception as e:
            return f"{type(e).__name__}: {e}"[:200]


def test_training_jobs_that_log_the_same_dataset_at_once_all_succeed(tmp_path):
    """Parallel trainings log one dataset: each finds it missing and inserts it, and all but
    one hit the store's unique (experiment, name, digest) (seen in a fresh-clone study; plain
    mlflow.log_input failed 5 of 6 such jobs here). datasets.log_input links the existing row."""
    import multiprocessing
    import sqlite3
    from concurrent.futures import ProcessPoolExecutor

    import mlflow

    db = tmp_path / "mlflow.db"
    uri = f"sqlite:///{db}"
    mlflow.set_tracking_uri(uri)
    experiment = mlflow.create_experiment("race")
    n = 4
    ctx = multiprocessing.get_context("spawn")  # a fork would share the parent's engine
    with ctx.Manager() as manager, ProcessPoolExecutor(n, mp_context=ctx) as pool:
        barrier = manager.Barrier(n, timeout=120)
        outcomes = list(pool.map(_log_same_dataset, [uri] * n, [experiment] * n, [barrier] * n))
    assert outcomes == ["ok"] * n
    with sqlite3.connect(db) as con:
        assert con.execute("select count(*) from datasets").fetchone() == (1,)
        links = con.execute("select count(*) from inputs where destination_type = 'RUN'")
        assert links.fetchone() == (n,)
