"""Model selection on validation data only, then one evaluation per test map."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from krocktrav.data.dataset import PatchSet
from krocktrav.io import atomic_path, read_json, write_json
from krocktrav.learn import metrics
from krocktrav.learn.tracking import open_study


def run(
    threads: int,
    selected_json: str,
    model_path: str,
    test_parquet: str,
    patch_dir: str,
    study_json: str,
    out_json: str,
    roc_png: str,
) -> dict:
    """Evaluate the chosen model on one test map, log to its MLflow run, write JSON + ROC."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mlflow
    import torch

    from krocktrav.learn import predictor

    torch.set_num_threads(threads)
    chosen = read_json(selected_json)
    test_map = Path(patch_dir).name
    test = PatchSet(test_parquet, [patch_dir])
    model = predictor.load(model_path)
    model.check_geometry(read_json(Path(patch_dir) / "geometry.json"), patch_dir)
    probs = model.predict(test.patches())
    m = metrics.summary(test.labels, probs)
    result = {"map": test_map, "point": chosen["point"], **m}

    fpr, tpr = metrics.roc_curve(test.labels, probs)
    fig, ax = plt.subplots(figsize=(4, 4))
    ax.plot(fpr, tpr, label=f"AUC {m['auc']:.3f}")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set(xlabel="false positive rate", ylabel="true positive rate", title=f"ROC {test_map}")
    ax.legend(loc="lower right")
    with atomic_path(roc_png) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)

    open_study(study_json)
    with mlflow.start_run(run_id=chosen["run_id"]):
        mlflow.log_metrics(
            {
                f"test_{k}_{test_map}": float(v)
                for k, v in m.items()
                if not isinstance(v, float) or np.isfinite(v)
            }
        )
        mlflow.log_artifact(str(roc_png), artifact_path="test")
    write_json(out_json, result)
    return result


def summarise(
    evaluation_jsons: list[str], selected_json: str, study_json: str, out_csv: str
) -> dict:
    """One table of every test map's metrics; the mean AUC goes to MLflow with it."""
    import mlflow
    import pandas as pd

    table = pd.DataFrame([read_json(p) for p in evaluation_jsons]).sort_values("map")
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    finite = table["auc"].dropna()
    summary = {
        "test_auc_mean": float(finite.mean()) if len(finite) else float("nan"),
        "test_accuracy_mean": float(table["accuracy"].mean()),
        "test_maps": int(len(table)),
        "test_maps_with_auc": int(len(finite)),
    }
    chosen = read_json(selected_json)
    study = open_study(study_json)
    # On the chosen point's run (beside its per-map metrics) and on the study's parent run.
    for run_id in (chosen["run_id"], study["study_run_id"]):
        with mlflow.start_run(run_id=run_id):
            mlflow.log_metrics({k: v for k, v in summary.items() if np.isfinite(v)})
            mlflow.log_artifact(out_csv, artifact_path="test")
    return summary
