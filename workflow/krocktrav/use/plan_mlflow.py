"""The planning benchmark's summary in MLflow: a child run `plan benchmark` of the study
(rule plan_summary), or any existing run (`log_summary_to_mlflow`).

Metric names: plan_success_<method> (over all maps), plan_success_<method>_<map>, with
_lo / _hi for the Wilson 95 % interval; plan_time_s_<method> (mean walking time of the
reached trials); plan_gap_<a>_vs_<b> (paired difference in success rate).
"""

from __future__ import annotations

import os

from krocktrav.io import read_json


def mlflow_metrics(summary: dict) -> dict[str, float]:
    """Metric names and values of a summary: plan_success_<method>[_<map>], its interval,
    plan_time_s_<method>, plan_gap_<a>_vs_<b>."""
    out = {}
    for r in summary["rows"]:
        tag = r["method"] if r["map"] == "all" else f"{r['method']}_{r['map']}"
        for key, suffix in (("success", ""), ("success_lo", "_lo"), ("success_hi", "_hi")):
            if r[key] is not None:
                out[f"plan_success_{tag}{suffix}"] = float(r[key])
        if r["map"] == "all" and r["time_s"] is not None:
            out[f"plan_time_s_{tag}"] = float(r["time_s"])
    for name, g in summary["paired_success_gap"].items():
        if g is not None:
            a, b = name.split("-")
            out[f"plan_gap_{a}_vs_{b}"] = g["gap"]
    return out


def log_summary_to_mlflow(summary_json: str, tracking_uri: str, run_id: str) -> dict[str, float]:
    """Log a plan summary's success rates (and intervals, times, gaps) as metrics of an
    existing MLflow run, and the summary file as an artifact; returns the metrics."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")  # no network here
    import mlflow

    metrics = mlflow_metrics(read_json(summary_json))
    client = mlflow.MlflowClient(tracking_uri=tracking_uri)
    client.get_run(run_id)  # fails clearly on an unknown run
    for k, v in sorted(metrics.items()):
        client.log_metric(run_id, k, v)
    client.log_artifact(run_id, summary_json, artifact_path="plan")
    return metrics


def log_to_study(summary_json: str, study_json: str) -> dict[str, float]:
    """The summary's metrics in a new child run of the study (like the evaluation summary:
    the study and training runs stay as trained); returns the metrics."""
    import mlflow

    from krocktrav.learn import tracking

    summary = read_json(summary_json)
    metrics = mlflow_metrics(summary)
    study = tracking.open_study(study_json)
    with tracking.child_run(study, "plan benchmark", {"krocktrav.role": "plan-benchmark"}):
        mlflow.log_metrics(tracking.finite(metrics))
        mlflow.log_artifact(summary_json, artifact_path="plan")
    return metrics
