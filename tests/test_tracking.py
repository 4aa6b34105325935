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
