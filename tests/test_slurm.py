"""The small study through a real SLURM cluster: `--executor slurm`, sbatch, sacct, and
its training jobs logging to an MLflow tracking server (the cluster set-up of docs/cluster.md).

Needs a running cluster (scripts/slurm/cluster.sh start; .ci/run starts one) and the
executor plugin; skips with the reason otherwise.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import ROOT, copy_project

SMALL = "tests/configs/small.yaml"
CLUSTER = "localcluster"  # scripts/slurm/cluster.sh's
# The whole run, bounded: a hang must not eat the suite's budget (the small DAG takes ~2.5
# minutes through SLURM on 2 cores).
RUN_TIMEOUT_S = 480


def _cluster_problem() -> str | None:
    """Why the SLURM test cannot run here, or None."""
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        return "snakemake-executor-plugin-slurm is not installed (pip install -e '.[slurm]')"
    for tool in ("sbatch", "sacct", "sacctmgr", "sinfo", "scontrol"):
        if shutil.which(tool) is None:
            return f"SLURM is not installed ({tool} not found): scripts/slurm/cluster.sh install"
    try:
        ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=20)
        nodes = subprocess.run(
            ["sinfo", "-h", "-N", "-o", "%T"], capture_output=True, text=True, timeout=20
        )
        acct = subprocess.run(
            ["sacctmgr", "-n", "list", "cluster"], capture_output=True, text=True, timeout=20
        )
    except subprocess.TimeoutExpired:
        return "SLURM does not answer: start it with scripts/slurm/cluster.sh start"
    if ping.returncode or "UP" not in ping.stdout:
        return "no SLURM cluster running: start one with scripts/slurm/cluster.sh start"
    # Never submit the test study to a real cluster (a login node running the tests).
    name = subprocess.run(
        ["scontrol", "show", "config"], capture_output=True, text=True, timeout=20
    ).stdout
    if not re.search(rf"^ClusterName\s*=\s*{CLUSTER}$", name, re.M):
        return f"the running SLURM cluster is not the local test cluster '{CLUSTER}'"
    if not re.search(r"^(idle|mixed|allocated)", nodes.stdout, re.M):
        return f"no usable SLURM node: {nodes.stdout.strip() or nodes.stderr.strip()}"
    if acct.returncode:
        return "SLURM has no accounting (slurmdbd): the executor polls sacct"
    return None


def _run(work, *args: str) -> tuple[int, str]:
    """Snakemake in `work`; on timeout SIGINT first (the executor then scancels its jobs)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", *args],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        out, _ = proc.communicate(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        pytest.fail(f"snakemake via SLURM did not finish in {RUN_TIMEOUT_S} s:\n{out[-5000:]}")
    return proc.returncode, out


def _sacct(job_ids: list[str]) -> dict[str, dict]:
    """sacct's record of each job (allocation lines only), by job id.

    slurmdbd may take a moment to record the last jobs: retry briefly."""
    fields = ["JobID", "JobName", "State", "Account", "Partition", "Comment"]
    rows: dict[str, dict] = {}
    for _ in range(20):
        res = subprocess.run(
            ["sacct", "-X", "-n", "-P", "-o", ",".join(fields), "-j", ",".join(job_ids)],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
        rows = {
            r["JobID"]: r
            for r in (
                dict(zip(fields, line.split("|"), strict=True))
                for line in res.stdout.splitlines()
                if line
            )
        }
        if set(job_ids) <= set(rows) and all(rows[j]["State"] == "COMPLETED" for j in job_ids):
            break
        time.sleep(0.5)
    return rows


@contextlib.contextmanager
def _tracking_server(tmp_path):
    """scripts/mlflow_server.sh on a free port; its URI. Stopped (by PID) afterwards."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "KROCK_MLFLOW_DIR": str(tmp_path / "mlflow-server"),
        "KROCK_MLFLOW_PORT": str(port),
        "KROCK_MLFLOW_BIN": os.path.join(os.path.dirname(sys.executable), "mlflow"),
    }
    script = str(ROOT / "scripts/mlflow_server.sh")
    res = subprocess.run([script, "start"], env=env, capture_output=True, text=True, timeout=150)
    assert res.returncode == 0, res.stderr
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        subprocess.run([script, "stop"], env=env, capture_output=True, timeout=60, check=True)


@pytest.mark.slow
def test_small_study_through_slurm(tmp_path):
    problem = _cluster_problem()
    if problem:
        pytest.skip(problem)
    # Only now: a skipped test starts no server.
    with _tracking_server(tmp_path) as uri:
        _study_through_slurm(tmp_path, uri)


def _study_through_slurm(tmp_path, uri):
    work = copy_project(tmp_path / "project")
    # The one place the tracking URI is set: the config (here an overlay on the small one).
    (work / "tracking.yaml").write_text(f"mlflow:\n  tracking_uri: {uri}\n")
    t0 = time.monotonic()
    # The study up to its evaluation (the maps, Grad-CAM, probe and plan stages run the
    # same way and would only add minutes).
    rc, out = _run(
        work,
        "results/small/evaluation/summary.csv",
        "--workflow-profile",
        "profiles/slurm",
        "--executor",
        "slurm",
        "--configfile",
        SMALL,
        "tracking.yaml",
        "--slurm-init-seconds-before-status-checks",
        "1",
        # A job's end is seen within 2 s (default 10): the test waits on the cluster.
        "--seconds-between-status-checks",
        "2",
    )
    wall = time.monotonic() - t0
    assert rc == 0, out[-6000:]

    # Outputs: the same study as the local run.
    results = work / "results/small"
    evaluation = json.loads((results / "evaluation/small_test.json").read_text())
    assert 0.0 <= evaluation["auc"] <= 1.0
    selected = json.loads((results / "models/selected.json").read_text())
    for point in (0, 1, 2):
        assert (results / f"models/p{point}/model.pt").stat().st_size > 0
    # The jobs logged to the server, not to a SQLite file of their own.
    assert json.loads((results / "mlflow/study.json").read_text())["tracking_uri"] == uri
    assert not (results / "mlflow.db").exists()
    import mlflow

    mlflow.set_tracking_uri(uri)
    run = mlflow.get_run(selected["run_id"])
    (ev,) = mlflow.search_runs(
        [run.info.experiment_id],
        output_format="list",
        filter_string="tags.`krocktrav.role` = 'evaluation'",
    )
    assert ev.data.metrics["test_auc"] == pytest.approx(evaluation["auc"], nan_ok=True)
    points = mlflow.search_runs(
        [run.info.experiment_id],
        output_format="list",
        filter_string="tags.`krocktrav.role` = 'sweep-point'",
    )
    assert len(points) == 3

    # Every job but the `all` target ran in a SLURM job: Snakemake prints `localrule` for
    # what it runs itself, and the executor logs each sbatch submission.
    local = set(re.findall(r"^localrule (\w+):", out, re.M))
    assert local <= {"all"}, f"jobs run outside SLURM: {local - {'all'}}"
    finished = re.findall(r"Finished jobid: \d+ \(Rule: (\w+)\)", out)
    assert len(finished) > 20, finished
    job_ids = re.findall(r"has been submitted with SLURM jobid (\d+)", out)
    assert job_ids, out[-3000:]
    # Grouping: far fewer SLURM jobs than Snakemake jobs.
    assert len(job_ids) <= len(finished) // 2, (len(job_ids), len(finished))

    # sacct lists every submission, all completed, under the profile's account and partition.
    rows = _sacct(job_ids)
    assert set(job_ids) <= set(rows), f"not in sacct: {set(job_ids) - set(rows)}"
    assert {rows[j]["State"] for j in job_ids} == {"COMPLETED"}, rows
    assert {rows[j]["Account"] for j in job_ids} == {"krock"}
    assert {rows[j]["Partition"] for j in job_ids} == {"debug"}
    assert len({rows[j]["JobName"] for j in job_ids}) == 1  # the run's id, one name for all
    comments = " ".join(rows[j]["Comment"] for j in job_ids)
    for unit in ("sim", "prep", "post", "train"):
        assert unit in comments, comments
    print(
        f"SLURM small study: {wall:.0f} s, {len(finished)} Snakemake jobs in "
        f"{len(job_ids)} SLURM jobs"
    )
