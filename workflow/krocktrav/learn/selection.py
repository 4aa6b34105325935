"""Model selection on validation data only; test sets are not read here.

Points that differ only by their seed are one configuration. The configuration with the
best mean validation AUC over its seeds wins, and its best seed is the selected model. How
far apart the top configurations are is reported beside their seed spread, so that a
difference smaller than what a change of seed does is called what it is: a tie.
"""

from __future__ import annotations

import logging
import math
import shutil
from pathlib import Path

import numpy as np

from krocktrav.config import configuration_key
from krocktrav.errors import KrockError
from krocktrav.files import atomic_path, read_json, write_json

log = logging.getLogger(__name__)
TOP = 3  # configurations reported with their spread


def configurations(points: list[dict]) -> list[dict]:
    """Per configuration: its points and validation AUC mean, spread (max - min) and std over
    seeds, best first (NaN AUCs last)."""
    groups: dict[str, list[dict]] = {}
    for p in points:
        groups.setdefault(configuration_key(p["hyperparameters"]), []).append(p)
    out = []
    for key, ps in groups.items():
        aucs = np.array([p["val_auc"] for p in ps], np.float64)
        ok = aucs[np.isfinite(aucs)]
        out.append(
            {
                "configuration": key,
                "points": [p["name"] for p in ps],
                "model": ps[0]["hyperparameters"]["model"],
                "seeds": [p["hyperparameters"]["seed"] for p in ps],
                "val_auc_mean": float(ok.mean()) if len(ok) else float("nan"),
                "val_auc_spread": float(ok.max() - ok.min()) if len(ok) > 1 else float("nan"),
                "val_auc_std": float(ok.std(ddof=1)) if len(ok) > 1 else float("nan"),
            }
        )
    return sorted(out, key=lambda c: -c["val_auc_mean"] if math.isfinite(c["val_auc_mean"]) else 1)


def verdict(configs: list[dict]) -> dict:
    """Is the best configuration ahead of the runner-up by more than a change of seed does?"""
    if len(configs) < 2 or not math.isfinite(configs[1]["val_auc_mean"]):
        spread = configs[0]["val_auc_spread"]
        return {
            "gap": float("nan"),
            "seed_spread": spread,
            "tie": False,
            "note": f"one configuration, nothing to compare; its seed spread {spread:.4f}",
        }
    a, b = configs[0], configs[1]
    gap = a["val_auc_mean"] - b["val_auc_mean"]
    spreads = [s for s in (a["val_auc_spread"], b["val_auc_spread"]) if math.isfinite(s)]
    if not spreads:
        return {
            "gap": gap,
            "tie": None,
            "note": "one seed per configuration: the seed spread is unknown, add seeds",
        }
    spread = max(spreads)
    tie = gap <= spread
    return {
        "gap": gap,
        "seed_spread": spread,
        "tie": tie,
        "note": (
            f"best configuration ahead by {gap:.4f} validation AUC, "
            f"{'within' if tie else 'beyond'} the seed spread {spread:.4f}"
            + (": a tie" if tie else "")
        ),
    }


def select(
    metrics_jsons: list[str],
    model_files: list[str],
    out_json: str,
    out_model: str,
    out_csv: str,
    study_json: str | None = None,
) -> dict:
    """Choose by validation AUC, copy the chosen model to `out_model` (the one model file
    every later stage reads), write selected.json and the sweep table; register the model.

    `model_files[i]` is the model of `metrics_jsons[i]`."""
    if len(model_files) != len(metrics_jsons):
        raise KrockError(
            f"select: {len(metrics_jsons)} metrics files but {len(model_files)} models"
        )
    points = [read_json(p) for p in metrics_jsons]
    configs = configurations(points)
    if not math.isfinite(configs[0]["val_auc_mean"]):
        raise KrockError(f"no sweep point has a validation AUC ({metrics_jsons})")
    best_cfg = configs[0]
    members = [p for p in points if p["name"] in best_cfg["points"]]
    best = max(
        (p for p in members if math.isfinite(p["val_auc"])),
        key=lambda p: (p["val_auc"], -points.index(p)),
    )
    v = verdict(configs)
    results = Path(out_json).resolve().parent.parent
    chosen = {
        "point": best["name"],
        # Relative to the results folder: a copied results folder uses its own copy.
        "model": str(Path(out_model).resolve().relative_to(results)),
        "val_auc": best["val_auc"],
        "run_id": best.get("run_id"),
        "model_id": best.get("model_id"),
        "hyperparameters": best["hyperparameters"],
        "configuration": {k: best_cfg[k] for k in best_cfg if k != "configuration"},
        "top": [{k: c[k] for k in c if k != "configuration"} for c in configs[:TOP]],
        **v,
        "candidates": {p["name"]: p["val_auc"] for p in points},
    }
    log.info("selected %s (%s): %s", best["name"], best["hyperparameters"]["model"], v["note"])
    with atomic_path(out_model) as tmp:
        shutil.copyfile(model_files[points.index(best)], tmp)
    table = sweep_table(points, configs)
    with atomic_path(out_csv) as tmp:
        table.to_csv(tmp, index=False)
    if study_json:
        chosen["registered"] = _register(study_json, chosen, out_csv)
    write_json(out_json, chosen)
    return chosen


def point_row(p: dict) -> dict:
    """A trained model's hyperparameters and validation metrics, as one table row."""
    hp = p["hyperparameters"]
    return {
        "point": p["name"],
        "model": hp["model"],
        "lr": hp["lr"] if hp["model"] != "hog_rf" else None,
        "seed": hp["seed"],
        "train_fraction": p.get("fraction", 1.0),
        "train_samples": p.get("train_samples"),
        "epochs_run": p.get("epochs_run"),
        "val_auc": p["val_auc"],
        "val_accuracy": p.get("val_accuracy"),
        "val_ece_before": p.get("val_ece_before"),
        "val_ece_after": p.get("val_ece_after"),
        "calibration": p.get("method"),
        "temperature": p.get("temperature"),
        "bias": p.get("bias"),
        "parameters": p.get("parameters"),
        "train_s": p.get("train_s"),
    }


def sweep_table(points: list[dict], configs: list[dict]):
    """One row per point, with its configuration's validation AUC mean and seed spread."""
    import pandas as pd

    of = {n: c for c in configs for n in c["points"]}
    return pd.DataFrame(
        [
            point_row(p)
            | {
                "configuration_val_auc_mean": of[p["name"]]["val_auc_mean"],
                "configuration_val_auc_spread": of[p["name"]]["val_auc_spread"],
            }
            for p in points
        ]
    )


def _register(study_json: str, chosen: dict, sweep_csv: str) -> dict | None:
    """The selected model in the model registry, and a `selection` child run holding the
    sweep table (the finished training runs are not written into)."""
    import mlflow

    from krocktrav.learn import tracking

    study = tracking.open_study(study_json)
    with tracking.child_run(study, "selection", {"krocktrav.role": "selection"}):
        mlflow.log_params(
            {"selected": chosen["point"], "model": chosen["hyperparameters"]["model"]}
        )
        mlflow.log_metrics(
            tracking.finite(
                {
                    "selected_val_auc": chosen["val_auc"],
                    "gap_to_runner_up": chosen["gap"],
                    "seed_spread": chosen.get("seed_spread", float("nan")),
                }
            )
        )
        mlflow.set_tag("krocktrav.verdict", chosen["note"])
        mlflow.log_artifact(sweep_csv)
    if not chosen.get("model_id"):
        return None
    mv = mlflow.register_model(
        f"models:/{chosen['model_id']}",
        study["registered_model"],
        await_registration_for=0,
        tags={"krocktrav.point": chosen["point"], "val_auc": f"{chosen['val_auc']:.5f}"},
    )
    return {"name": mv.name, "version": str(mv.version)}
