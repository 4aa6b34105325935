"""Probability calibration: temperature scaling fitted on validation, and how to measure it.

A network trained with cross-entropy and early-stopped on AUC ranks well but is often
over- or under-confident. One temperature T (p = sigmoid(logit / T)), fitted by maximum
likelihood on the validation set, fixes the confidence without changing the ranking: AUC,
average precision and every ROC/PR curve stay the same, only probabilities move.
"""

from __future__ import annotations

import numpy as np

BINS = 15  # equal-width confidence bins of the reliability diagram and the ECE


def _nll(logits: np.ndarray, labels: np.ndarray, t: float) -> float:
    z = logits / t
    # log(1 + exp(-|z|)) + max(z, 0) - y z: stable binary cross-entropy.
    return float(np.mean(np.logaddexp(0.0, z) - labels * z))


def fit_temperature(logits: np.ndarray, labels: np.ndarray) -> float:
    """The temperature minimising validation log-loss; 1 when there is nothing to fit."""
    from scipy.optimize import minimize_scalar

    z = np.asarray(logits, np.float64)
    y = np.asarray(labels, np.float64)
    if len(z) == 0 or y.min() == y.max():
        return 1.0
    res = minimize_scalar(
        lambda log_t: _nll(z, y, float(np.exp(log_t))), bounds=(-4.0, 4.0), method="bounded"
    )
    return float(np.exp(res.x))


def reliability(probs: np.ndarray, labels: np.ndarray, bins: int = BINS) -> dict:
    """Per equal-width bin of predicted probability: mean prediction, observed traversable
    share and sample count (empty bins hold NaN and 0)."""
    p = np.asarray(probs, np.float64)
    y = np.asarray(labels, np.float64)
    idx = np.minimum((p * bins).astype(int), bins - 1)
    count = np.bincount(idx, minlength=bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        conf = np.bincount(idx, p, bins) / count
        freq = np.bincount(idx, y, bins) / count
    return {"mean_predicted": conf, "observed": freq, "count": count}


def ece(probs: np.ndarray, labels: np.ndarray, bins: int = BINS) -> float:
    """Expected calibration error: the count-weighted mean |observed - predicted| over bins."""
    r = reliability(probs, labels, bins)
    n = r["count"].sum()
    if n == 0:
        return float("nan")
    ok = r["count"] > 0
    return float(np.sum(r["count"][ok] * np.abs(r["observed"][ok] - r["mean_predicted"][ok])) / n)


def ece_floor(probs: np.ndarray, bins: int = BINS, draws: int = 200, seed: int = 0) -> float:
    """The ECE that a perfectly calibrated model with these probabilities would show on as
    many samples: labels drawn as Bernoulli(p), the mean ECE over `draws` draws (seeded).

    The ECE of a finite sample is biased upwards (|observed - predicted| of a bin is never
    negative), most where bins hold few samples: a measured ECE near its floor cannot be
    told from perfect calibration. Samples are drawn independently; a run's samples are
    correlated, so the true floor is higher still."""
    p = np.asarray(probs, np.float64)
    if len(p) == 0:
        return float("nan")
    idx = np.minimum((p * bins).astype(int), bins - 1)
    onehot = np.zeros((len(p), bins))
    onehot[np.arange(len(p)), idx] = 1.0
    y = np.random.default_rng(seed).random((draws, len(p))) < p
    # Per bin: |sum of labels - sum of predictions| / n, summed over bins, is the ECE.
    return float(np.mean(np.abs(y @ onehot - p @ onehot).sum(axis=1)) / len(p))
