"""Evaluation on the held-out test maps: one job per map, every model of the study.

Each job scores the selected model, every other sweep point, the learning-curve models and
the ensemble (the maps' model with its retrained seeds ens<k>, averaged) on its map
(test metrics of unselected points fill the tables; they never choose anything), saves
every prediction, and logs a child run of the study. The summary over a set of maps is its
own job and its own run: adding a map adds runs, it overwrites none.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from krocktrav.data.dataset import PatchSet
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import read_json, write_json, write_parquet
from krocktrav.learn import metrics, predictor, temperature_scaling

log = logging.getLogger(__name__)

# Metrics logged to MLflow for the selected model (test_<key>) and per model (<name>.test_...).
LOGGED = ("auc", "average_precision", "accuracy", "precision", "recall", "f1", "ece")
PER_MODEL_LOGGED = ("auc", "average_precision")
# The ensemble's name in the tables: member 0 (the maps' model) and the ens<k> averaged.
ENSEMBLE = "ensemble"


def score(
    labels: np.ndarray,
    logits: np.ndarray,
    calibrate,
    runs: np.ndarray,
    n_boot: int,
    threshold: float,
) -> tuple[dict, dict, np.ndarray]:
    """Metrics of one model on one map (calibrated probabilities: `calibrate(logits)`), 95%
    intervals over runs, ECE before and after calibration; and the bootstrap replicates of
    AUC and AP."""
    raw = predictor.sigmoid(logits)
    probs = calibrate(logits)
    m = metrics.summary(labels, probs, threshold)
    reps = {}
    for key, stat in (
        ("auc", metrics.weighted_auc),
        ("average_precision", metrics.weighted_average_precision),
    ):
        reps[key] = metrics.bootstrap_replicates(labels, probs, runs, stat, n_boot)
        m[f"{key}_lo"], m[f"{key}_hi"] = metrics.percentile_interval(reps[key])
    m["ece_before"] = temperature_scaling.ece(raw, labels)
    m["ece"] = temperature_scaling.ece(probs, labels)
    m["ece_floor"] = temperature_scaling.ece_floor(probs)
    m["runs"] = int(len(np.unique(runs)))
    return m, reps, probs


def ensemble(
    labels: np.ndarray, member_probs: np.ndarray, runs: np.ndarray, n_boot: int, threshold: float
) -> tuple[dict, dict, np.ndarray, np.ndarray]:
    """The ensemble's metrics from its members' calibrated probabilities (members, n): their
    mean is its probability, their standard deviation its spread. Beside score()'s metrics:
    the mean spread and how well the spread ranks the samples it gets wrong (AUC of spread
    against error at `threshold`; 0.5 = the spread says nothing about where it errs),
    beside how well the mean probability's closeness to `threshold` alone ranks them."""
    probs = member_probs.mean(axis=0)
    spread = member_probs.std(axis=0)
    p = np.clip(probs, 1e-7, 1 - 1e-7)
    m, reps, _ = score(labels, np.log(p / (1 - p)), predictor.sigmoid, runs, n_boot, threshold)
    wrong = (probs > threshold) != np.asarray(labels).astype(bool)
    m["members"] = int(len(member_probs))
    m["spread_mean"] = float(spread.mean()) if len(spread) else float("nan")
    m["spread_error_auc"] = metrics.auc(wrong, spread)
    # The yardstick: the probability's own closeness to the threshold ranks errors too (a
    # spread is largest near 0.5); a spread that knows more must beat it.
    m["margin_error_auc"] = metrics.auc(wrong, -np.abs(probs - threshold))
    m["error_rate"] = float(wrong.mean()) if len(wrong) else float("nan")
    return m, reps, probs, spread


def run(
    *,
    threads: int,
    device: str,
    selected_json: str,
    model_files: list[str],
    test_parquet: str,
    patch_dir: str,
    study_json: str,
    n_boot: int,
    threshold: float,
    out_json: str,
    out_predictions: str,
    out_bootstrap: str,
    out_figure: str,
    ensemble_base: str = "selected",
) -> dict:
    """Evaluate every model in `model_files` (named by their folder: p<i>, lc<pct>, ens<k>)
    on one test map, and the ensemble of `ensemble_base` (a point, or the selected one)
    and the ens<k> where there are members; write metrics, predictions, bootstrap
    replicates and a figure; log a run."""
    import pandas as pd
    import torch

    torch.set_num_threads(threads)
    chosen = read_json(selected_json)
    test_map = Path(patch_dir).name
    test = PatchSet(test_parquet, [patch_dir])
    geometry = read_json(Path(patch_dir) / "geometry.json")
    x, labels = test.patches(), test.labels
    runs = metrics.run_ids(test.samples)
    per_model, preds, boots, member_probs = {}, [], [], []
    # The ensemble: its base model (member 0) and the ens<k> retrained from it.
    base = chosen["point"] if ensemble_base == "selected" else ensemble_base
    for f in model_files:
        name = Path(f).parent.name
        model = predictor.load(f, device)
        model.check_geometry(geometry, patch_dir)
        logits = model.logits(x)
        m, reps, probs = score(labels, logits, model.calibrated, runs, n_boot, threshold)
        m |= {"model": model.name, "selected": name == chosen["point"]}
        m |= {"temperature": model.temperature, "bias": model.bias}
        m["calibration"] = model.calibration.get("method", "temperature")
        per_model[name] = m
        log.info(
            "%s %s on %s: AUC %.4f [%.4f, %.4f], AP %.4f, ECE %.4f -> %.4f",
            name,
            model.name,
            test_map,
            m["auc"],
            m["auc_lo"],
            m["auc_hi"],
            m["average_precision"],
            m["ece_before"],
            m["ece"],
        )
        preds.append(
            test.samples[["map", "index", "seed", "episode", "t"]].assign(
                model=name,
                probability=probs,
                probability_uncalibrated=predictor.sigmoid(logits),
                label=test.samples["label"].to_numpy().astype(np.int8),
            )
        )
        boots.append(pd.DataFrame({"model": name, "replicate": np.arange(n_boot), **reps}))
        if name == base or name.startswith("ens"):
            member_probs.append(probs)
    if chosen["point"] not in per_model:
        raise ValueError(f"selected point {chosen['point']} is not among {list(per_model)}")
    if len(member_probs) > 1:
        m, reps, probs, spread = ensemble(labels, np.stack(member_probs), runs, n_boot, threshold)
        m |= {"model": f"ensemble of {len(member_probs)}", "selected": False, "base": base}
        per_model[ENSEMBLE] = m
        log.info(
            "ensemble of %d on %s: AUC %.4f [%.4f, %.4f], ECE %.4f; spread ranks errors "
            "with AUC %.4f",
            len(member_probs),
            test_map,
            m["auc"],
            m["auc_lo"],
            m["auc_hi"],
            m["ece"],
            m["spread_error_auc"],
        )
        preds.append(
            preds[0][["map", "index", "seed", "episode", "t", "label"]].assign(
                model=ENSEMBLE, probability=probs, probability_uncalibrated=probs, spread=spread
            )
        )
        boots.append(pd.DataFrame({"model": ENSEMBLE, "replicate": np.arange(n_boot), **reps}))
    sel = per_model[chosen["point"]]
    result = {
        "map": test_map,
        "point": chosen["point"],
        "samples": int(len(labels)),
        "runs": int(len(np.unique(runs))),
        "traversable_fraction": float(labels.mean()) if len(labels) else float("nan"),
        "single_class": bool(len(labels) == 0 or labels.min() == labels.max()),
        **{k: v for k, v in sel.items() if k not in ("model", "selected")},
        "models": per_model,
    }
    predictions = pd.concat(preds, ignore_index=True)
    write_parquet(out_predictions, predictions)
    write_parquet(out_bootstrap, pd.concat(boots, ignore_index=True))
    figure(predictions, per_model, chosen["point"], test_map, out_figure)
    write_json(out_json, result)
    _log_run(study_json, chosen, test, result, out_figure, out_json)
    return result


def _log_run(study_json, chosen, test, result, out_figure, out_json) -> None:
    import mlflow

    from krocktrav.learn import datasets, tracking

    study = tracking.open_study(study_json)
    name = result["map"]
    ds = datasets.dataset(test.samples, f"test_{name}")
    with tracking.child_run(
        study, f"evaluate {name}", {"krocktrav.role": "evaluation", "krocktrav.map": name}
    ):
        datasets.log_input(ds, "test")
        mlflow.log_params({"map": name, "selected": chosen["point"], "samples": result["samples"]})
        sel = result["models"][chosen["point"]]
        keys = [*LOGGED, "ece_before", "auc_lo", "auc_hi"]
        mlflow.log_metrics(
            tracking.finite({f"test_{k}": sel[k] for k in keys}),
            model_id=chosen.get("model_id"),
            dataset=ds,
        )
        mlflow.log_metrics(
            tracking.finite(
                {
                    f"{n}.test_{k}": m[k]
                    for n, m in result["models"].items()
                    for k in PER_MODEL_LOGGED
                }
                | {
                    f"{ENSEMBLE}.test_{k}": result["models"][ENSEMBLE][k]
                    for k in ("ece", "spread_mean", "spread_error_auc", "margin_error_auc")
                    if ENSEMBLE in result["models"]
                }
            )
        )
        mlflow.log_artifact(str(out_figure))
        mlflow.log_artifact(str(out_json))


def figure(predictions, per_model: dict, selected: str, title: str, path: str) -> None:
    """ROC and precision-recall curves of every model (the selected one bold, the baseline
    dashed) and the selected model's reliability diagram before and after calibration."""
    plt = pyplot()

    fig, (roc, pr, rel) = plt.subplots(1, 3, figsize=(13, 4.2))
    for name, g in predictions.groupby("model", sort=False):
        m = per_model[name]
        y, p = g["label"].to_numpy(), g["probability"].to_numpy()
        if m["selected"]:
            style = {"lw": 2.2, "color": "C3", "zorder": 3}
        elif m["model"] == "hog_rf":
            style = {"lw": 1.2, "ls": "--", "color": "k"}
        else:
            style = {"lw": 0.8, "alpha": 0.5}
        if np.isfinite(m["auc"]):
            fpr, tpr = metrics.roc_curve(y, p)
            roc.plot(fpr, tpr, label=f"{name} {m['model']} {m['auc']:.3f}", **style)
            rec, prec = metrics.pr_curve(y, p)
            pr.plot(rec, prec, label=f"{name} {m['average_precision']:.3f}", **style)
        if m["selected"]:
            for col, label, st in (
                ("probability_uncalibrated", f"before (ECE {m['ece_before']:.3f})", ":"),
                ("probability", f"after (ECE {m['ece']:.3f})", "-"),
            ):
                r = temperature_scaling.reliability(g[col].to_numpy(), y)
                ok = r["count"] > 0
                rel.plot(r["mean_predicted"][ok], r["observed"][ok], "o" + st, label=label)
    roc.plot([0, 1], [0, 1], "k:", lw=0.8)
    roc.set(xlabel="false positive rate", ylabel="true positive rate", title=f"ROC {title}")
    pr.set(xlabel="recall", ylabel="precision", title="precision-recall (traversable)")
    rel.plot([0, 1], [0, 1], "k:", lw=0.8)
    rel.set(
        xlabel="predicted probability",
        ylabel="observed traversable share",
        title=f"reliability, {selected}",
        xlim=(0, 1),
        ylim=(0, 1),
    )
    for ax in (roc, pr, rel):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="lower right" if ax is not pr else "lower left")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
