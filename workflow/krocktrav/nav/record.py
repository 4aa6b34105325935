"""The navigation benchmark in MLflow: child runs `plan tuning` (the sweep on the training
maps) and `plan benchmark` (the test maps) of the study, or any existing run
(`log_summary_to_mlflow`).

Metric names: plan_<measure>_<method>[_<map>] with measure success_feasible,
correct_refusal, false_refusal, score (success plus correct refusal), spl, ece, and
_lo / _hi for their 95 % intervals; plan_time_s_<method>; plan_gap_<a>_vs_<b> (paired
difference in score) with its interval; plan_pairs_<class>.
"""

from __future__ import annotations

import os

from krocktrav.files import read_json

RATES = ("success_feasible", "correct_refusal", "false_refusal", "score")


def mlflow_metrics(summary: dict) -> dict[str, float]:
    """Metric names and values of a summary (see the module's docstring)."""
    out = {}
    for r in summary["rows"]:
        tag = r["method"] if r["map"] == "all" else f"{r['method']}_{r['map']}"
        for key in RATES:
            v = r[key]
            for field, suffix in (("rate", ""), ("lo", "_lo"), ("hi", "_hi")):
                if v[field] is not None:
                    out[f"plan_{key}_{tag}{suffix}"] = float(v[field])
        for key in ("spl", "ece", "success"):
            if r[key] is not None:
                out[f"plan_{key}_{tag}"] = float(r[key])
        if r["map"] == "all" and r["time_s"] is not None:
            out[f"plan_time_s_{tag}"] = float(r["time_s"])
    for name, g in summary["paired"].items():
        if g is not None:
            a, b = name.split("-")
            out[f"plan_gap_{a}_vs_{b}"] = g["gap"]
            for s in ("lo", "hi"):
                if g[f"gap_{s}"] is not None:
                    out[f"plan_gap_{a}_vs_{b}_{s}"] = g[f"gap_{s}"]
    for c, n in summary["classes"].items():
        out[f"plan_pairs_{c}"] = float(n)
    return out


def log_summary_to_mlflow(summary_json: str, tracking_uri: str, run_id: str) -> dict[str, float]:
    """Log a plan summary's metrics to an existing MLflow run, and the summary file as an
    artifact; returns the metrics."""
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")  # no network here
    import mlflow

    metrics = mlflow_metrics(read_json(summary_json))
    client = mlflow.MlflowClient(tracking_uri=tracking_uri)
    client.get_run(run_id)  # fails clearly on an unknown run
    for k, v in sorted(metrics.items()):
        client.log_metric(run_id, k, v)
    client.log_artifact(run_id, summary_json, artifact_path="plan")
    return metrics


def log_to_study(
    summary_json: str, study_json: str, params: dict | None = None, figures: list[str] = ()
) -> dict[str, float]:
    """The summary's metrics, the benchmark's parameters and figures in a new child run
    of the study (the study and training runs stay as trained); returns the metrics."""
    import mlflow

    from krocktrav.learn import tracking

    metrics = mlflow_metrics(read_json(summary_json))
    study = tracking.open_study(study_json)
    with tracking.child_run(study, "plan benchmark", {"krocktrav.role": "plan-benchmark"}):
        if params:
            mlflow.log_params(params)
        mlflow.log_metrics(tracking.finite(metrics))
        mlflow.log_artifact(summary_json, artifact_path="plan")
        for f in figures:
            mlflow.log_artifact(f, artifact_path="plan")
    return metrics


def log_tuning(tuning: dict, tuning_json: str, study_json: str) -> None:
    """The sweep on the training maps: per kind and variant its cost, calibration,
    threshold and right-decision rate; the chosen ones as params."""
    import mlflow

    from krocktrav.learn import tracking

    study = tracking.open_study(study_json)
    name = "plan tuning " + " ".join(sorted(tuning["methods"]))
    with tracking.child_run(study, name, {"krocktrav.role": "plan-tuning"}):
        for kind, m in tuning["methods"].items():
            mlflow.log_params(
                {
                    f"{kind}.failure_m": m["cost"].get("failure_m"),
                    f"{kind}.heading_tolerance_deg": m["cost"].get("heading_tolerance_deg"),
                    f"{kind}.min_success": m["min_success"],
                    f"{kind}.calibration_a": round(m["calibration"]["a"], 6),
                    f"{kind}.calibration_b": round(m["calibration"]["b"], 6),
                }
            )
        metrics = {}
        for r in tuning["sweep"]:
            tag = f"{r['kind']}_v{r['variant']}"
            metrics[f"tune_right_decisions_{tag}"] = r["right_decisions"]
            metrics[f"tune_ece_{tag}"] = r["ece"]
            metrics[f"tune_walks_{tag}"] = r["walks"]
        mlflow.log_metrics(tracking.finite(metrics))
        mlflow.log_artifact(tuning_json, artifact_path="plan")
