"""The study's tables over a set of test maps: every model of the sweep, the selected one
per map, the learning curve.

Means over maps leave out single-class maps (no AUC there) and say how many maps they
cover. Their 95% intervals come from the per-map bootstraps over runs (evaluate.py saves
the replicates): replicate b of the mean is the mean of the maps' replicates b.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from krocktrav.figures import pyplot, save_figure
from krocktrav.files import atomic_path, read_json, read_parquet, write_json

MEANS = ("auc", "average_precision", "accuracy", "f1", "ece_before", "ece", "ece_floor")
# The ensemble's own: its members' mean spread, and how well the spread ranks its errors.
ENSEMBLE_MEANS = ("spread_mean", "spread_error_auc", "margin_error_auc")
# models.csv: the mean test AUC minus the selected model's, paired (not a test_ mean: the
# selected model's headline and the ensemble's means take only those).
PAIRED = "paired_auc_minus_selected"


def _interval(values: np.ndarray) -> tuple[float, float]:
    v = values[np.isfinite(values)]
    if len(v) == 0:
        return float("nan"), float("nan")
    lo, hi = np.quantile(v, [0.025, 0.975])
    return float(lo), float(hi)


def _mean_replicates(bootstraps, maps: list[dict], name: str, k: str) -> np.ndarray:
    """Replicate b of the mean over maps: the mean of the maps' replicates b."""
    if not maps:
        return np.full(1, np.nan)
    return np.stack(
        [
            bootstraps[(bootstraps["map"] == e["map"]) & (bootstraps["model"] == name)][
                k
            ].to_numpy()
            for e in maps
        ]
    ).mean(axis=0)


def model_table(evaluations: list[dict], bootstraps, sweep) -> object:
    """One row per model: validation metrics (from its metrics.json) beside test means over
    the maps with both classes, with intervals, and the number of maps they cover; and the
    model's mean test AUC minus the selected model's, paired: every model is scored on the
    same resamples of a map's runs, so replicate b of the difference is the difference of
    the replicates b (`paired_auc_minus_selected`, `_lo`, `_hi`)."""
    import pandas as pd

    maps = [e for e in evaluations if not e["single_class"]]
    names = list(evaluations[0]["models"])
    chosen = [n for n in names if evaluations[0]["models"][n]["selected"]]
    if chosen:
        chosen_auc = np.array([e["models"][chosen[0]]["auc"] for e in maps], float)
        chosen_reps = _mean_replicates(bootstraps, maps, chosen[0], "auc")
    rows = []
    for name in names:
        per_map = {e["map"]: e["models"][name] for e in evaluations}
        row = {"model_name": name, "model": per_map[evaluations[0]["map"]]["model"]}
        row["selected"] = bool(per_map[evaluations[0]["map"]]["selected"])
        for k in MEANS + ENSEMBLE_MEANS:
            ranked = ("auc", "average_precision", "spread_error_auc", "margin_error_auc")
            src = maps if k in ranked else evaluations
            vals = np.array([per_map[e["map"]].get(k, np.nan) for e in src], float)
            if k in ENSEMBLE_MEANS and not np.isfinite(vals).any():
                continue  # a single model has no spread
            row[f"test_{k}_mean"] = float(np.nanmean(vals)) if len(vals) else float("nan")
        for k in ("auc", "average_precision"):
            reps = _mean_replicates(bootstraps, maps, name, k)
            row[f"test_{k}_mean_lo"], row[f"test_{k}_mean_hi"] = _interval(reps)
            if k == "auc" and chosen:
                mine = np.array([per_map[e["map"]]["auc"] for e in maps], float)
                lo, hi = _interval(reps - chosen_reps)
                row[PAIRED] = float(np.mean(mine - chosen_auc)) if maps else float("nan")
                row[f"{PAIRED}_lo"], row[f"{PAIRED}_hi"] = lo, hi
        row["test_maps_in_mean"] = len(maps)
        row["test_maps"] = len(evaluations)
        for e in evaluations:
            row[f"auc_{e['map']}"] = per_map[e["map"]]["auc"]
        rows.append(row)
    table = pd.DataFrame(rows)
    if sweep is not None:
        val = sweep.rename(columns={"point": "model_name"}).drop(columns=["model"])
        table = table.merge(val, on="model_name", how="left")
    return table


def run(
    evaluation_jsons: list[str],
    bootstrap_parquets: list[str],
    selected_json: str,
    metrics_jsons: list[str],
    study_json: str,
    out_dir: str,
) -> dict:
    """summary.csv (selected model per map), models.csv (every model), learning_curve.csv
    and .png, summary.json; and a child run of the study for this set of maps."""
    import pandas as pd

    evaluations = sorted((read_json(p) for p in evaluation_jsons), key=lambda e: e["map"])
    boots = pd.concat(
        [
            read_parquet(p).assign(map=Path(p).name.removesuffix(".bootstrap.parquet"))
            for p in bootstrap_parquets
        ],
        ignore_index=True,
    )
    chosen = read_json(selected_json)
    out = Path(out_dir)
    per_map = pd.DataFrame([{k: v for k, v in e.items() if k != "models"} for e in evaluations])
    from krocktrav.learn.selection import point_row

    trained = pd.DataFrame([point_row(read_json(p)) for p in metrics_jsons])
    models = model_table(evaluations, boots, trained)
    sel = models[models["model_name"] == chosen["point"]].iloc[0]
    curve = learning_curve(models, chosen)
    files = {
        "summary.csv": per_map,
        "models.csv": models,
        "learning_curve.csv": curve,
    }
    for name, table in files.items():
        with atomic_path(out / name) as tmp:
            table.to_csv(tmp, index=False)
    curve_figure(curve, evaluations, out / "learning_curve.png")
    maps = [e["map"] for e in evaluations]
    summary = {
        "maps": maps,
        "maps_key": hashlib.sha256(",".join(maps).encode()).hexdigest()[:12],
        "single_class_maps": [e["map"] for e in evaluations if e["single_class"]],
        "test_maps": len(maps),
        "test_maps_in_mean": int(sel["test_maps_in_mean"]),
        "selected": chosen["point"],
        "selected_model": chosen["hyperparameters"]["model"],
        "selected_val_auc": chosen["val_auc"],
        **{
            k: float(sel[k])
            for k in models.columns
            if k.startswith("test_") and k.endswith(("_mean", "_lo", "_hi"))
        },
        **ensemble_means(models, evaluations),
        **paired_differences(models),
        "files": sorted([*files, "learning_curve.png"]),
    }
    write_json(out / "summary.json", summary)
    _log_run(study_json, summary, out)
    return summary


def paired_differences(models) -> dict:
    """Each other model's mean test AUC minus the selected one's, with the paired interval
    (MLflow metrics of the summary run: `test_auc_minus_selected_<model>[_lo|_hi]`)."""
    out = {}
    if PAIRED not in models:
        return out
    for _, r in models[~models["selected"]].iterrows():
        for k in ("", "_lo", "_hi"):
            out[f"test_auc_minus_selected_{r['model_name']}{k}"] = float(r[f"{PAIRED}{k}"])
    return out


def ensemble_means(models, evaluations: list[dict]) -> dict:
    """The ensemble's test means and intervals (ensemble_test_...), where the study has one."""
    from krocktrav.learn.evaluate import ENSEMBLE

    rows = models[models["model_name"] == ENSEMBLE]
    if rows.empty:
        return {}
    row = rows.iloc[0]
    return {
        f"ensemble_{k}": float(row[k])
        for k in models.columns
        if k.startswith("test_") and k.endswith(("_mean", "_lo", "_hi")) and np.isfinite(row[k])
    } | {
        "ensemble_members": int(evaluations[0]["models"][ENSEMBLE]["members"]),
        "ensemble_base": evaluations[0]["models"][ENSEMBLE]["base"],
    }


def learning_curve(models, chosen: dict):
    """Test AUC of the selected configuration against its share of the training runs."""
    import pandas as pd

    rows = []
    for _, r in models.iterrows():
        if r["model_name"] == chosen["point"]:
            frac = 1.0
        elif str(r["model_name"]).startswith("lc"):
            frac = int(str(r["model_name"])[2:]) / 100
        else:
            continue
        rows.append(
            {
                "fraction": frac,
                "model_name": r["model_name"],
                "test_auc_mean": r["test_auc_mean"],
                "test_auc_mean_lo": r["test_auc_mean_lo"],
                "test_auc_mean_hi": r["test_auc_mean_hi"],
                "test_maps_in_mean": r["test_maps_in_mean"],
                "val_auc": r.get("val_auc", np.nan),
                "train_samples": r.get("train_samples", np.nan),
            }
        )
    return pd.DataFrame(rows).sort_values("fraction").reset_index(drop=True)


def curve_figure(curve, evaluations: list[dict], path: Path) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(5, 4))
    f = curve["fraction"].to_numpy() * 100
    for e in evaluations:
        if e["single_class"]:
            continue
        y = [e["models"][n]["auc"] for n in curve["model_name"]]
        ax.plot(f, y, color="0.7", lw=0.8)
    ax.fill_between(f, curve["test_auc_mean_lo"], curve["test_auc_mean_hi"], alpha=0.25, color="C0")
    n = int(curve["test_maps_in_mean"].iloc[0]) if len(curve) else 0
    ax.plot(f, curve["test_auc_mean"], "o-", color="C0", label=f"mean over {n} test maps (95%)")
    if "val_auc" in curve:
        ax.plot(f, curve["val_auc"], "s--", color="C1", label="validation")
    ax.set(
        xscale="log",
        xlabel="share of the training runs (%)",
        ylabel="AUC",
        title="learning curve (grey: each test map)",
    )
    ax.set_xticks(f, [f"{v:g}" for v in f])
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


# The study run's headline: the selected model's scores over the evaluated maps.
HEADLINE = (
    "selected_val_auc",
    "test_auc_mean",
    "test_auc_mean_lo",
    "test_auc_mean_hi",
    "test_average_precision_mean",
    "test_ece_mean",
    "test_maps_in_mean",
)


def log_headline(study: dict, summary: dict) -> None:
    """The selected model's headline metrics on the study run itself (its page showed
    none). Written here, by the summary, so that the study run never depends on the test
    maps in Snakemake's graph; a later summary (another set of maps) overwrites them, and
    the tag krocktrav.headline_maps says which set they are of."""
    import time

    import mlflow
    from mlflow.entities import Metric

    from krocktrav.learn import tracking

    ts = int(time.time() * 1000)
    values = tracking.finite({k: summary[k] for k in HEADLINE if k in summary})
    client = mlflow.MlflowClient()
    run_id = study["study_run_id"]
    client.log_batch(run_id, metrics=[Metric(k, v, ts, 0) for k, v in values.items()])
    client.set_tag(
        run_id, "krocktrav.selected", f"{summary['selected']} ({summary.get('selected_model', '')})"
    )
    client.set_tag(run_id, "krocktrav.headline_maps", ",".join(summary["maps"])[:5000])


def _log_run(study_json: str, summary: dict, out: Path) -> None:
    """A new child run for this set of maps, and the headline on the study run."""
    import mlflow

    from krocktrav.learn import tracking

    study = tracking.open_study(study_json)
    with tracking.child_run(
        study,
        f"evaluation summary ({summary['test_maps']} maps)",
        {"krocktrav.role": "evaluation-summary", "krocktrav.maps": summary["maps_key"]},
    ):
        mlflow.log_params(
            {"maps": ",".join(summary["maps"])[:6000], "selected": summary["selected"]}
        )
        mlflow.log_metrics(
            tracking.finite(
                {
                    k: summary[k]
                    for k in summary
                    if k.startswith(("test_", "ensemble_test_"))
                    and isinstance(summary[k], int | float)
                }
            )
        )
        for f in summary["files"]:
            mlflow.log_artifact(str(out / f))
        mlflow.log_artifact(str(out / "summary.json"))
    log_headline(study, summary)
