"""The estimator against the simulator's own ceiling (the oracle stage, data.oracle).

Per test map, from R repeats of each sampled pose (data.oracle: by default the campaign's
own walk replayed to the pose, jittered and walked on):
- repeatability: the share of pairs of repeats of a pose with the same label;
- the oracle: each repeat predicted by the mean label of the pose's other R - 1 repeats
  (leave one out), scored by AUC over every (pose, repeat): no estimator that sees only
  the pose can rank these labels much better (more repeats would sharpen it a little: it
  is a floor under the true ceiling);
- the selected network's AUC on the same labels (its calibrated probability of the pose),
  and the paired gap oracle minus network;
- how often a repeat's label equals the campaign's label of the pose, and the AUC of the
  repeats' mean label, and of the network, for the campaign labels of these poses.
Intervals are 95% bootstraps over whole campaign runs (the poses of one run are
correlated), the same resamples for the oracle and the network, so the gap is paired.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.errors import DataError
from krocktrav.files import atomic_path, read_json, read_parquet, write_json
from krocktrav.learn import metrics

log = logging.getLogger(__name__)


def loo_scores(labels: np.ndarray) -> np.ndarray:
    """(poses, R) labels -> each repeat's leave-one-out mean of its pose's other repeats."""
    r = labels.shape[1]
    return (labels.sum(axis=1, keepdims=True) - labels) / (r - 1)


def repeatability(labels: np.ndarray) -> float:
    """Mean over poses of the share of pairs of repeats that agree."""
    r = labels.shape[1]
    k = labels.sum(axis=1)
    agree = (k * (k - 1) + (r - k) * (r - k - 1)) / (r * (r - 1))
    return float(agree.mean())


def pose_arrays(table: pd.DataFrame, probability: pd.Series) -> dict:
    """One map's oracle table as arrays per pose: labels (poses, R), campaign label, run,
    and the network's probability (from its predictions by test-set index)."""
    table = table.sort_values(["index", "repeat"])
    r = int(table["repeat"].max()) + 1
    idx = table["index"].to_numpy().reshape(-1, r)
    if len(table) % r or not (idx == idx[:, :1]).all():
        raise DataError("oracle table: every pose needs the same number of repeats")
    idx = idx[:, 0]
    missing = np.setdiff1d(idx, probability.index.to_numpy())
    if len(missing):
        raise DataError(f"no network prediction for test-set index {missing[:5].tolist()}")
    first = table.iloc[::r]
    return {
        "map": str(table["map"].iloc[0]),
        "labels": table["label"].to_numpy().reshape(-1, r).astype(np.float64),
        "campaign": first["campaign_label"].to_numpy().astype(np.float64),
        "runs": metrics.run_ids(first),
        "p": probability.loc[idx].to_numpy(np.float64),
    }


def score(a: dict, n_boot: int) -> dict:
    """The figures of the module docstring from `pose_arrays` (or several maps' joined)."""
    labels, campaign, runs, p = a["labels"], a["campaign"], a["runs"], a["p"]
    r = labels.shape[1]
    y, runs_r = labels.ravel(), np.repeat(runs, r)
    out = {
        "map": a["map"],
        "poses": int(len(labels)),
        "repeats": r,
        "runs": int(len(np.unique(runs))),
        "repeats_traversable": float(y.mean()),
        "campaign_traversable": float(campaign.mean()),
        "repeatability": repeatability(labels),
        "campaign_agreement": float((labels == campaign[:, None]).mean()),
        "single_class": bool(len(y) == 0 or y.min() == y.max()),
    }
    if not out["single_class"]:
        oracle, network = loo_scores(labels).ravel(), np.repeat(p, r)
        o_reps = metrics.bootstrap_replicates(y, oracle, runs_r, n_boot=n_boot)
        n_reps = metrics.bootstrap_replicates(y, network, runs_r, n_boot=n_boot)
        out["oracle_auc"] = metrics.auc(y, oracle)
        out["network_auc"] = metrics.auc(y, network)
        out["gap"] = out["oracle_auc"] - out["network_auc"]
        for name, reps in (
            ("oracle_auc", o_reps),
            ("network_auc", n_reps),
            ("gap", o_reps - n_reps),
        ):
            out[f"{name}_lo"], out[f"{name}_hi"] = metrics.percentile_interval(reps)
    if len(campaign) and campaign.min() != campaign.max():
        mean = labels.mean(axis=1)
        out["oracle_campaign_auc"] = metrics.auc(campaign, mean)
        out["network_campaign_auc"] = metrics.auc(campaign, p)
    return out


def joined(arrays: list[dict]) -> dict:
    """Several maps' pose arrays as one (runs stay apart: they carry the map's name)."""
    return {
        "map": "all",
        **{k: np.concatenate([a[k] for a in arrays]) for k in ("labels", "campaign", "runs", "p")},
    }


def run(
    oracle_tables: list[str],
    predictions: list[str],
    selected_json: str,
    n_boot: int,
    out_dir: str,
    study_json: str | None = None,
) -> pd.DataFrame:
    """The `krocktrav oracle-summary` command: summary.csv / .json and a figure."""
    point = read_json(selected_json)["point"]
    arrays, rows, protocols = [], [], set()
    for t_path, p_path in zip(oracle_tables, predictions, strict=True):
        pr = read_parquet(p_path)
        pr = pr[pr["model"] == point]
        if pr.empty:
            raise DataError(f"{p_path}: no predictions of the selected model {point}")
        table = read_parquet(t_path)
        protocols.update(table["protocol"].astype(str).unique())
        try:
            arrays.append(pose_arrays(table, pr.set_index("index")["probability"]))
        except DataError as e:
            raise DataError(f"{t_path} with {p_path}: {e}") from None
        rows.append(score(arrays[-1], n_boot))
        log.info(
            "%s: oracle %s, network %s",
            rows[-1]["map"],
            rows[-1].get("oracle_auc"),
            rows[-1].get("network_auc"),
        )
    rows.append(score(joined(arrays), n_boot))
    summary = pd.DataFrame(rows)
    per_map = summary[summary["map"] != "all"]
    two = per_map[~per_map["single_class"]]
    head = {
        "point": point,
        "protocol": ",".join(sorted(protocols)),
        "maps": int(len(per_map)),
        "maps_in_mean": int(len(two)),
        "oracle_auc_mean": float(two["oracle_auc"].mean()) if len(two) else float("nan"),
        "network_auc_mean": float(two["network_auc"].mean()) if len(two) else float("nan"),
        "repeatability_mean": float(per_map["repeatability"].mean()),
        "campaign_agreement_mean": float(per_map["campaign_agreement"].mean()),
        "pooled": rows[-1],
    }
    out = Path(out_dir)
    with atomic_path(out / "summary.csv") as tmp:
        summary.to_csv(tmp, index=False, float_format="%.6g")
    figure(summary, out / "ceiling.png")
    write_json(out / "summary.json", head | {"per_map": rows[:-1]})
    if study_json:
        _log_run(study_json, head, rows, out)
    return summary


def figure(summary: pd.DataFrame, path: Path) -> None:
    """Per map: the oracle's AUC and the network's on the same repeats' labels, with
    their 95% intervals."""
    from krocktrav.figures import pyplot, save_figure

    plt = pyplot()
    s = summary[~summary["single_class"]].reset_index(drop=True)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(s) + 2), 4.0))
    x = np.arange(len(s))
    for off, key, colour, name in (
        (-0.15, "oracle_auc", "tab:green", "oracle (mean of the other repeats)"),
        (0.15, "network_auc", "tab:blue", "selected network"),
    ):
        v = s[key].to_numpy()
        err = np.stack([v - s[f"{key}_lo"], s[f"{key}_hi"] - v])
        ax.errorbar(x + off, v, yerr=err, fmt="o", color=colour, capsize=3, label=name)
    ax.set_xticks(x, s["map"], rotation=45, ha="right")
    ax.set_ylabel("AUC on the repeats' labels")
    ax.set_ylim(
        max(0.0, float(np.nanmin(s[["oracle_auc_lo", "network_auc_lo"]].to_numpy())) - 0.05), 1.0
    )
    ax.grid(axis="y", alpha=0.3)
    ax.legend(loc="lower left")
    ax.set_title("The network against the simulator's own repeatability (95% over runs)")
    fig.tight_layout()
    save_figure(fig, path)


def _log_run(study_json: str, head: dict, rows: list[dict], out: Path) -> None:
    import mlflow

    from krocktrav.learn import tracking

    study = tracking.open_study(study_json)
    keys = ("oracle_auc", "network_auc", "gap", "repeatability", "campaign_agreement")
    with tracking.child_run(study, f"oracle ({head['maps']} maps)", {"krocktrav.role": "oracle"}):
        mlflow.log_params({"selected": head["point"], "maps": head["maps"]})
        values = {f"{r['map']}.{k}": r[k] for r in rows for k in keys if k in r}
        values |= {k: head[k] for k in head if k.endswith("_mean")}
        mlflow.log_metrics(tracking.finite(values))
        mlflow.log_artifact(str(out / "ceiling.png"))
        mlflow.log_artifact(str(out / "summary.json"))
