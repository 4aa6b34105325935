"""Binary classification metrics, with scikit-learn's definitions (tests check they agree;
numpy alone, so that a job that scores does not import scikit-learn and SciPy, ~1.3 CPU-s),
and a bootstrap over runs for intervals.

Samples of one run (map, seed, episode) are strongly correlated, so intervals come from a
cluster bootstrap: runs are resampled with replacement, each run bringing all its samples.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def _single_class(labels: np.ndarray) -> bool:
    return bool(labels.all() or not labels.any())


def auc(labels: np.ndarray, scores: np.ndarray) -> float:
    """Area under the ROC curve (tied scores count half); NaN for a single class."""
    labels = np.asarray(labels).astype(bool)
    if _single_class(labels):
        return float("nan")
    return float(weighted_auc(labels, scores, np.ones(len(labels)))[0])


def _curve_counts(labels: np.ndarray, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """True and false positives above each distinct score, from the highest down (tied
    scores are one threshold)."""
    labels = np.asarray(labels).astype(bool)
    scores = np.asarray(scores, np.float64)
    order = np.argsort(-scores, kind="stable")
    s, y = scores[order], labels[order]
    ends = np.r_[np.flatnonzero(s[1:] != s[:-1]), len(s) - 1]
    tps = np.cumsum(y)[ends]
    return tps, ends + 1 - tps


def roc_curve(labels: np.ndarray, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """False and true positive rates from (0, 0); tied scores are one point of the curve."""
    tps, fps = _curve_counts(labels, scores)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.r_[0, fps] / fps[-1], np.r_[0, tps] / tps[-1]


def average_precision(labels: np.ndarray, scores: np.ndarray) -> float:
    """Area under the precision-recall curve (step-wise); NaN for a single class."""
    labels = np.asarray(labels).astype(bool)
    if _single_class(labels):
        return float("nan")
    return float(weighted_average_precision(labels, scores, np.ones(len(labels)))[0])


def pr_curve(labels: np.ndarray, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Recall and precision along the decision threshold, from the highest score down."""
    tps, fps = _curve_counts(labels, scores)
    with np.errstate(invalid="ignore", divide="ignore"):
        return tps / tps[-1], tps / (tps + fps)


def summary(labels: np.ndarray, probs: np.ndarray, threshold: float = 0.5) -> dict[str, float]:
    """AUC, average precision and the confusion counts at `threshold` with what follows
    from them (accuracy, precision, recall and F1 of the traversable class)."""
    labels = np.asarray(labels).astype(bool)
    pred = np.asarray(probs) > threshold
    tp, fp = int((pred & labels).sum()), int((pred & ~labels).sum())
    fn, tn = int((~pred & labels).sum()), int((~pred & ~labels).sum())
    n = max(1, len(labels))
    return {
        "auc": auc(labels, probs),
        "average_precision": average_precision(labels, probs),
        "accuracy": (tp + tn) / n,
        "precision": tp / max(1, tp + fp),
        "recall": tp / max(1, tp + fn),
        "f1": 2 * tp / max(1, 2 * tp + fp + fn),
        "majority_accuracy": max(labels.mean(), 1 - labels.mean()) if len(labels) else 0.0,
        "traversable_fraction": float(labels.mean()) if len(labels) else float("nan"),
        "tp": tp,
        "tn": tn,
        "fp": fp,
        "fn": fn,
        "samples": int(len(labels)),
    }


def weighted_auc(labels: np.ndarray, scores: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """AUC of one or many weightings of the same samples: `weights` (n,) or (b, n) -> (b,).

    One sort serves every weighting: per distinct score, the weight of negatives below it
    plus half the tied ones, summed over the positives. NaN where a class has no weight.
    """
    labels = np.asarray(labels).astype(bool)
    w = np.atleast_2d(np.asarray(weights, np.float64))
    order = np.argsort(np.asarray(scores), kind="stable")
    s = np.asarray(scores)[order]
    starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])
    wo, lo = w[:, order], labels[order]
    pos = np.add.reduceat(wo * lo, starts, axis=1)
    neg = np.add.reduceat(wo * ~lo, starts, axis=1)
    below = np.cumsum(neg, axis=1) - neg
    num = (pos * (below + 0.5 * neg)).sum(axis=1)
    den = pos.sum(axis=1) * neg.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / den, np.nan)


def weighted_average_precision(
    labels: np.ndarray, scores: np.ndarray, weights: np.ndarray
) -> np.ndarray:
    """Average precision of one or many weightings: `weights` (n,) or (b, n) -> (b,).

    As scikit-learn's: sum over distinct thresholds (high to low) of the recall gained
    times the precision there. NaN where there is no positive weight."""
    labels = np.asarray(labels).astype(bool)
    w = np.atleast_2d(np.asarray(weights, np.float64))
    order = np.argsort(-np.asarray(scores, np.float64), kind="stable")
    s = np.asarray(scores)[order]
    starts = np.flatnonzero(np.r_[True, s[1:] != s[:-1]])
    wo, lo = w[:, order], labels[order]
    pos = np.add.reduceat(wo * lo, starts, axis=1)
    tp = np.cumsum(pos, axis=1)
    seen = np.cumsum(np.add.reduceat(wo, starts, axis=1), axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(seen > 0, tp / seen, 0.0)
        total = tp[:, -1]
        return np.where(total > 0, (pos * precision).sum(axis=1) / total, np.nan)


def bootstrap_replicates(
    labels: np.ndarray,
    scores: np.ndarray,
    runs: np.ndarray,
    stat: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = weighted_auc,
    n_boot: int = 1000,
    seed: int = 0,
) -> np.ndarray:
    """`stat` on `n_boot` bootstrap resamples of whole runs; all NaN under two runs.

    `runs` labels each sample with its run (any hashable values); `stat(labels, scores,
    weights (b, n))` returns b values, weights being how often each sample's run was drawn.
    The same seed gives the same resamples for every model scored on the same samples.
    """
    _, run_idx = np.unique(np.asarray(runs), return_inverse=True)
    n_runs = int(run_idx.max()) + 1 if len(run_idx) else 0
    if n_runs < 2:
        return np.full(n_boot, np.nan)
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(n_runs, np.full(n_runs, 1.0 / n_runs), size=n_boot)
    out = np.empty(n_boot)
    for b in range(0, n_boot, 100):  # bounded memory: 100 weightings of n samples at a time
        out[b : b + 100] = stat(labels, scores, counts[b : b + 100][:, run_idx])
    return out


def percentile_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
    """The central `level` percentile interval of the finite values (NaN if none)."""
    values = np.asarray(values, np.float64)
    finite = values[np.isfinite(values)]
    if len(finite) == 0:
        return float("nan"), float("nan")
    a = round((1 - level) / 2, 12)  # 0.025, not 0.025000000000000022
    lo, hi = np.quantile(finite, [a, 1 - a])
    return float(lo), float(hi)


def bootstrap_interval(
    labels: np.ndarray,
    scores: np.ndarray,
    runs: np.ndarray,
    stat: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = weighted_auc,
    n_boot: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile interval of `stat` over a bootstrap of whole runs (bootstrap_replicates)."""
    values = bootstrap_replicates(labels, scores, runs, stat, n_boot, seed)
    return percentile_interval(values, level)


def run_ids(samples) -> np.ndarray:
    """One label per sample naming its run (map, seed, episode) in a samples table."""
    return (
        samples["map"].astype(str)
        + "/"
        + samples["seed"].astype(str)
        + "/"
        + samples["episode"].astype(str)
    ).to_numpy()
