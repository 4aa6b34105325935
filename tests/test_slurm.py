"""The small study through a real SLURM cluster: `--executor slurm`, sbatch, sacct, and
its training jobs logging to an MLflow tracking server (the cluster set-up of docs/cluster.md).

Needs a running cluster (scripts/slurm/cluster.sh start; .ci/run starts one) and the
executor plugin; skips with the reason otherwise.
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
import time

import pytest

from conftest import ROOT, copy_project

# The cluster checks, sacct, the tracking server and Snakemake's SLURM arguments are the
# benchmark's (benchmarks/slurm_small.py times the same run for docs/cluster.md).
_spec = importlib.util.spec_from_file_location("slurm_small", ROOT / "benchmarks/slurm_small.py")
S = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(S)

# The whole run, bounded: a hang must not eat the suite's budget (the small DAG takes ~2.5
# minutes through SLURM on 2 cores).
RUN_TIMEOUT_S = 480


def _run(work, *args: str) -> tuple[int, str]:
    """Snakemake in `work`, bounded (on timeout the executor cancels its jobs)."""
    rc, out = S.run_snakemake(work, list(args), RUN_TIMEOUT_S)
    if rc is None:
        pytest.fail(f"snakemake via SLURM did not finish in {RUN_TIMEOUT_S} s:\n{out[-5000:]}")
    return rc, out


@pytest.mark.slow
def test_small_study_through_slurm(tmp_path):
    problem = S.cluster_problem()
    if problem:
        pytest.skip(problem)
    # Only now: a skipped test starts no server.
    with S.tracking_server(tmp_path / "mlflow-server") as uri:
        _study_through_slurm(tmp_path, uri)


def _study_through_slurm(tmp_path, uri):
    work = copy_project(tmp_path / "project")
    # The one place the tracking URI is set: the config (here an overlay on the small one).
    # The sweep's three trainings only: the learning curve and the ensemble member train the
    # same way and would add two SLURM trainings (~1 min of a 2-core machine).
    (work / "tracking.yaml").write_text(
        f"mlflow:\n  tracking_uri: {uri}\n"
        "train:\n  learning_curve: {fractions: []}\n  ensemble: {members: 1}\n"
    )
    t0 = time.monotonic()
    # The study up to its model selection: the campaign, its preparation and the sweep (the
    # test maps' evaluation, the maps, Grad-CAM, probe and plan stages run in the same
    # groups and would only add minutes to the suite; benchmarks/slurm_small.py times the
    # study up to its evaluation).
    rc, out = _run(work, *S.slurm_args("tracking.yaml", "results/small/models/selected.json"))
    wall = time.monotonic() - t0
    assert rc == 0, out[-6000:]

    # Outputs: the same study as the local run.
    results = work / "results/small"
    selected = json.loads((results / "models/selected.json").read_text())
    for point in (0, 1, 2):
        assert (results / f"models/p{point}/model.pt").stat().st_size > 0
    # The jobs logged to the server, not to a SQLite file of their own.
    assert json.loads((results / "mlflow/study.json").read_text())["tracking_uri"] == uri
    assert not (results / "mlflow.db").exists()
    import mlflow

    mlflow.set_tracking_uri(uri)
    run = mlflow.get_run(selected["run_id"])
    assert run.data.metrics["best_val_auc"] == pytest.approx(selected["val_auc"])
    points = mlflow.search_runs(
        [run.info.experiment_id],
        output_format="list",
        filter_string="tags.`krocktrav.role` = 'sweep-point'",
    )
    assert len(points) == 3

    # Every job but the `all` target ran in a SLURM job: Snakemake prints `localrule` for
    # what it runs itself, and the executor logs each sbatch submission.
    c = S.count(out)
    local, finished, job_ids = c["local"], c["finished"], c["slurm_ids"]
    assert local <= {"all"}, f"jobs run outside SLURM: {local - {'all'}}"
    assert len(finished) > 20, finished
    assert job_ids, out[-3000:]
    # Grouping: far fewer SLURM jobs than Snakemake jobs.
    assert len(job_ids) <= len(finished) // 2, (len(job_ids), len(finished))

    # sacct lists every submission, all completed, under the profile's account and partition.
    rows = S.sacct(job_ids)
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


def test_the_campaign_spreads_over_slurm_jobs_of_two_maps_each(tmp_path):
    """A dry run of the default study through the SLURM profile: every `sim` group job holds
    at most `group-components: sim` maps' simulations, and every simulation is in one.
    (Grouping calibrate or advancement with them joined every map into one piece through
    calibration.json: the whole campaign was one SLURM job on one node.)"""
    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        pytest.skip("snakemake-executor-plugin-slurm is not installed (pip install -e '.[slurm]')")
    import yaml

    per_job = yaml.safe_load((ROOT / "profiles/slurm/config.yaml").read_text())["group-components"][
        "sim"
    ]
    work = copy_project(tmp_path / "project")
    res = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--workflow-profile", "profiles/slurm"],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    blocks = re.split(r"\n(?=\[[^\]]*\] Group job )", res.stdout)
    sims = [b for b in blocks if re.match(r"\[[^\]]*\] Group job sim ", b)]
    maps = [set(re.findall(r"wildcards: map=(\w+)", b)) for b in sims]
    simulations = sum(len(re.findall(r"^\s+rule simulate:", b, re.M)) for b in sims)
    total = int(re.search(r"^simulate\s+(\d+)$", res.stdout, re.M).group(1))
    assert simulations == total > 0
    assert max(len(m) for m in maps) <= per_job, maps
    assert len(sims) >= len(set().union(*maps)) / per_job
    assert not any(re.search(r"^\s+rule (calibrate|advancement):", b, re.M) for b in sims)
