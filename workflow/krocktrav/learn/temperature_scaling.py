"""Probability calibration fitted on validation, the method chosen there, and its measures.

A network trained with cross-entropy and early-stopped on AUC ranks well but is often
over- or under-confident. Every method here maps the logit z to p = sigmoid(z / T + b),
fitted by maximum likelihood on the validation set: `none` (T 1, b 0), `temperature` (T
only) and `platt` (T and b: also a shift, for a model optimistic or pessimistic
throughout). All are increasing in z, so AUC, average precision and every ROC/PR curve
stay the same; only probabilities move. `choose` picks the method by its log-loss on
validation runs it was not fitted on (grouped K-fold), then fits it on all of them.
"""

from __future__ import annotations

import numpy as np

from krocktrav.learn.predictor import calibrate

BINS = 15  # equal-width confidence bins of the reliability diagram and the ECE


def _nll(logits: np.ndarray, labels: np.ndarray, t: float = 1.0, bias: float = 0.0) -> float:
    """Mean log-loss of sigmoid(logit / t + bias)."""
    z = logits / t + bias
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


def fit_platt(logits: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    """(T, b) minimising validation log-loss of sigmoid(z / T + b); (1, 0) when there is
    nothing to fit. 1 / T is bounded to [1e-3, 1e3] (separable validation sets)."""
    from scipy.optimize import minimize

    z = np.asarray(logits, np.float64)
    y = np.asarray(labels, np.float64)
    if len(z) == 0 or y.min() == y.max():
        return 1.0, 0.0
    res = minimize(
        lambda v: _nll(z, y, 1.0 / v[0], v[1]),
        x0=np.array([1.0, 0.0]),
        method="L-BFGS-B",
        bounds=[(1e-3, 1e3), (-50.0, 50.0)],
    )
    return float(1.0 / res.x[0]), float(res.x[1])


METHODS = ("none", "temperature", "platt")  # in order of parameters: ties go to the first


def fit(method: str, logits: np.ndarray, labels: np.ndarray) -> tuple[float, float]:
    """(T, b) of `method` fitted on these logits and labels."""
    if method == "none":
        return 1.0, 0.0
    if method == "temperature":
        return fit_temperature(logits, labels), 0.0
    if method == "platt":
        return fit_platt(logits, labels)
    raise ValueError(f"calibration method {method!r}: expected one of {METHODS}")


def choose(
    logits: np.ndarray, labels: np.ndarray, groups: np.ndarray, folds: int = 5, seed: int = 0
) -> dict:
    """The method with the lowest log-loss on held-out validation runs, fitted on them all.

    `groups` are the samples' run ids: the folds hold whole runs out (a run's samples are
    correlated). Returns method, temperature, bias and per method its held-out log-loss
    and ECE (`cv`); a method must beat a simpler one by 0.1% of log-loss to be chosen."""
    z = np.asarray(logits, np.float64)
    y = np.asarray(labels, np.float64)
    g = np.asarray(groups)
    uniq = np.unique(g)
    k = min(folds, len(uniq))
    cv: dict = {}
    if k >= 2 and y.min() != y.max():
        fold_of = np.empty(len(uniq), np.int64)  # runs dealt to folds in a seeded order
        fold_of[np.random.default_rng(seed).permutation(len(uniq))] = np.arange(len(uniq)) % k
        fold = fold_of[np.searchsorted(uniq, g)]
        for m in METHODS:
            held = np.empty_like(z)  # each fold's logits calibrated by the other folds' fit
            for f in range(k):
                t, b = fit(m, z[fold != f], y[fold != f])
                held[fold == f] = z[fold == f] / t + b
            cv[m] = {"log_loss": _nll(held, y), "ece": ece(calibrate(held), y)}
    best = METHODS[1]  # too few runs to compare: the temperature, as before
    if cv:
        best = METHODS[0]
        for m in METHODS[1:]:
            if cv[m]["log_loss"] < cv[best]["log_loss"] * (1 - 1e-3):
                best = m
    t, b = fit(best, z, y)
    return {"method": best, "temperature": t, "bias": b, "cv": cv, "folds": k}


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
