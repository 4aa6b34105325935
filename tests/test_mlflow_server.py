"""Many writers, one MLflow tracking server: two training jobs at once, both runs found.

The same commands the workflow's rules run (`krocktrav mlflow-init`, `krocktrav train`),
against scripts/mlflow_server.sh on a free local port, with artifacts served by it.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT
from krocktrav.files import write_npy

SERVER = ROOT / "scripts/mlflow_server.sh"
KROCKTRAV = str(Path(sys.executable).parent / "krocktrav")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tiny_dataset(root: Path) -> Path:
    """dataset/{train,validation}.parquet indexing patches/toy/patches.npy (docs/formats.md):
    patches with a wall ahead are not traversable, flat ones are."""
    rng = np.random.default_rng(0)
    n = 384
    x = rng.normal(0, 0.01, (n, 33, 33)).astype(np.float32)
    label = (rng.random(n) < 0.5).astype(np.int8)
    x[label == 0, :, 24:27] += 0.3
    patch_dir = root / "patches/toy"
    patch_dir.mkdir(parents=True)
    write_npy(patch_dir / "patches.npy", x)  # with its checksum (read_npy checks it)
    rows = pd.DataFrame(
        {
            "map": "toy",
            "seed": 0,
            "episode": np.arange(n) // 32,
            "index": np.arange(n),
            "label": label,
        }
    )
    out = root / "dataset"
    out.mkdir()
    (out / "geometry.json").write_text(json.dumps({"pixels": 33, "resolution_m": 0.02}))
    rows.iloc[:256].to_parquet(out / "train.parquet")
    rows.iloc[256:].reset_index(drop=True).to_parquet(out / "validation.parquet")
    return out


@pytest.fixture
def server(tmp_path):
    """A tracking server in tmp_path; stopped (by PID) after the test."""
    env = {
        **os.environ,
        "KROCK_MLFLOW_DIR": str(tmp_path / "server"),
        "KROCK_MLFLOW_PORT": str(_free_port()),
        "KROCK_MLFLOW_BIN": str(Path(sys.executable).parent / "mlflow"),
    }
    start = subprocess.run(
        [str(SERVER), "start"], env=env, capture_output=True, text=True, timeout=150
    )
    assert start.returncode == 0, start.stderr
    uri = subprocess.run(
        [str(SERVER), "uri"], env=env, capture_output=True, text=True, check=True
    ).stdout.strip()
    yield uri, tmp_path / "server"
    stop = subprocess.run(
        [str(SERVER), "stop"], env=env, capture_output=True, text=True, timeout=60
    )
    assert stop.returncode == 0, stop.stderr


def test_two_training_jobs_at_once_log_to_one_server(server, tmp_path):
    uri, server_dir = server
    assert uri.startswith("http://127.0.0.1:")
    dataset = _tiny_dataset(tmp_path / "results")
    work = tmp_path / "job_cwd"  # where a job runs: no local store may appear there
    work.mkdir()
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"}
    env.pop("MLFLOW_TRACKING_URI", None)

    # The study, once upstream (rule mlflow_init), with the server as the one tracking URI.
    cfg = {"mlflow": {"tracking_uri": uri, "experiment": "server-test"}}
    study = tmp_path / "results/mlflow/study.json"
    subprocess.run(
        [KROCKTRAV, "mlflow-init", "--config", json.dumps(cfg), "--train-maps", "toy"]
        + ["--out", str(study)],
        cwd=work,
        env=env,
        check=True,
        capture_output=True,
        timeout=120,
    )
    assert json.loads(study.read_text())["tracking_uri"] == uri

    # Two sweep points at the same time, as two SLURM jobs would (rule train's command).
    t0 = time.monotonic()
    jobs = []
    for point, lr in enumerate((1e-3, 3e-3)):
        from krocktrav import config as kconfig

        base = kconfig.validate({"maps": {"train": ["toy"], "test": ["none"]}})
        base["train"] |= {"epochs": 2, "tail_epochs": 0, "batch_size": 32}
        base["train"]["sweep"] = [{"model": ["cnn"], "lr": [lr], "seed": [point]}]
        (hp,) = kconfig.sweep_points(base)
        out_dir = tmp_path / f"results/models/p{point}"
        jobs.append(
            subprocess.Popen(
                [
                    KROCKTRAV,
                    "train",
                    "--hp",
                    json.dumps(hp),
                    "--name",
                    f"p{point}",
                    "--threads",
                    "1",
                    "--config",
                    json.dumps({"train": {"device": base["train"]["device"]}}),
                    "--train",
                    str(dataset / "train.parquet"),
                    "--validation",
                    str(dataset / "validation.parquet"),
                    "--patches",
                    str(dataset.parent / "patches/toy"),
                    "--geometry",
                    str(dataset / "geometry.json"),
                    "--study",
                    str(study),
                    "--out-dir",
                    str(out_dir),
                ],
                cwd=work,
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
        )
    outs = [j.communicate(timeout=180)[0] for j in jobs]
    assert [j.returncode for j in jobs] == [0, 0], "\n".join(o[-3000:] for o in outs)
    both_s = time.monotonic() - t0

    import mlflow
    from mlflow.tracking import MlflowClient

    mlflow.set_tracking_uri(uri)
    info = json.loads(study.read_text())
    runs = mlflow.search_runs([info["experiment_id"]], output_format="list")
    points = {
        r.data.tags["krocktrav.name"].removeprefix("p"): r
        for r in runs
        if r.data.tags.get("krocktrav.role") == "sweep-point"
    }
    assert set(points) == {"0", "1"}
    client = MlflowClient(uri)
    for point, run in points.items():
        metrics = json.loads((tmp_path / f"results/models/p{point}/metrics.json").read_text())
        assert run.info.run_id == metrics["run_id"] and run.info.status == "FINISHED"
        assert run.data.tags["mlflow.parentRunId"] == info["study_run_id"]
        assert run.data.metrics["best_val_auc"] == pytest.approx(metrics["val_auc"])
        assert len(client.get_metric_history(run.info.run_id, "val_auc")) == 2  # per epoch
        # The model went through the server into its artifact folder.
        assert run.info.artifact_uri.startswith("mlflow-artifacts:")
        (logged,) = client.search_logged_models(
            [info["experiment_id"]], filter_string=f"source_run_id = '{run.info.run_id}'"
        )
        assert logged.model_id == metrics["model_id"]
        stored = list((server_dir / "artifacts").rglob(f"{logged.model_id}/**/MLmodel"))
        assert len(stored) == 1 and stored[0].stat().st_size > 0
    # Nothing fell back to a local store in the jobs' folder.
    assert not (work / "mlflow.db").exists() and not (work / "mlruns").exists()
    print(f"two concurrent training jobs against the server: {both_s:.1f} s")


def _start_time(pid: int) -> str:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1].split()[19]


def _stop(state: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "KROCK_MLFLOW_DIR": str(state), "KROCK_MLFLOW_PORT": str(_free_port())}
    return subprocess.run(
        [str(SERVER), "stop"], env=env, capture_output=True, text=True, timeout=60
    )


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_stop_leaves_a_process_that_took_the_pid_alone(tmp_path):
    """The PID file's PID now belongs to another program (the server died, the PID was
    reused): `stop` must not kill it. Real processes, real signals."""
    state = tmp_path / "server"
    state.mkdir()
    pidfile = state / "server.pid"
    # Not a server at all; then one that looks like one but started at another time.
    other = subprocess.Popen(["sleep", "300"])
    looks = subprocess.Popen(
        [sys.executable, "-c", "import time; time.sleep(300)", "mlflow", "server"]
    )
    try:
        for proc, content in ((other, f"{other.pid}\n"), (looks, f"{looks.pid}\n1\n")):
            pidfile.write_text(content)
            res = _stop(state)
            assert res.returncode == 0, res.stderr
            assert "is not the server this script started" in res.stderr
            assert proc.poll() is None, "stop killed a process it did not start"
            assert not pidfile.exists()  # the stale PID file is gone
        # The same process with its real start time recorded is the one: stopped.
        pidfile.write_text(f"{looks.pid}\n{_start_time(looks.pid)}\n")
        res = _stop(state)
        assert res.returncode == 0 and f"stopped ({looks.pid})" in res.stderr, res.stderr
        assert looks.wait(timeout=10) is not None
    finally:
        for proc in (other, looks):
            proc.kill()
            proc.wait()


def test_stop_stops_the_server_it_started(server):
    _, state = server
    pid, started = (state / "server.pid").read_text().split()
    assert started == _start_time(int(pid))  # the start time is recorded beside the PID
    res = _stop(state)
    assert res.returncode == 0 and f"stopped ({pid})" in res.stderr, res.stderr
    # Gone, or a zombie its parent (init, in a container not always quick) has not reaped.
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1][0]
    except FileNotFoundError:
        state = "gone"
    assert state in ("Z", "gone")
