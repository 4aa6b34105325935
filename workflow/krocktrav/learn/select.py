"""Model selection: the sweep point with the best validation AUC; test sets are not read."""

from __future__ import annotations

import math
import shutil

from krocktrav.errors import KrockError
from krocktrav.io import atomic_path, read_json, write_json


def select(metrics_jsons: list[str], model_files: list[str], out_json: str, out_model: str) -> dict:
    """The sweep point with the best validation AUC; test sets are not read here.

    `model_files[i]` is the model of `metrics_jsons[i]`; the chosen one is copied to
    `out_model`, the one model file every later stage reads."""
    if len(model_files) != len(metrics_jsons):
        raise KrockError(
            f"select: {len(metrics_jsons)} metrics files but {len(model_files)} models"
        )
    points = [read_json(p) for p in metrics_jsons]
    scored = [p for p in points if not math.isnan(p["val_auc"])]
    if not scored:
        raise KrockError(f"no sweep point has a validation AUC ({metrics_jsons})")
    best = max(scored, key=lambda p: (p["val_auc"], -p["point"]))
    chosen = {
        "point": best["point"],
        "val_auc": best["val_auc"],
        "run_id": best["run_id"],
        "hyperparameters": best["hyperparameters"],
        "candidates": {p["point"]: p["val_auc"] for p in points},
    }
    with atomic_path(out_model) as tmp:
        shutil.copyfile(model_files[points.index(best)], tmp)
    write_json(out_json, chosen)
    return chosen
