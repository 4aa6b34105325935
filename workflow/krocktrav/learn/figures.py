"""A training run's own figures, logged as its MLflow artifacts: the learning curves, the
confusion matrix and the reliability diagram on validation at the kept epoch."""

from __future__ import annotations

import numpy as np

from krocktrav.figures import pyplot
from krocktrav.learn import temperature_scaling


def close(fig) -> None:
    pyplot().close(fig)


def curves(history: list[dict], kept: int):
    """Training loss and validation AUC / accuracy per epoch, the kept epoch marked."""
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.2), layout="constrained")
    ep = [h["epoch"] + 1 for h in history]
    a.plot(ep, [h["train_loss"] for h in history], "o-")
    a.set(xlabel="epoch", ylabel="training loss (BCE)")
    b.plot(ep, [h["val_auc"] for h in history], "o-", label="validation AUC")
    b.plot(ep, [h["val_accuracy"] for h in history], "s--", label="validation accuracy")
    for ax in (a, b):
        ax.axvline(kept + 1, color="0.5", lw=0.8, ls=":")
    b.set(xlabel="epoch (dotted: kept)", ylabel="score")
    b.legend(fontsize=7)
    return fig


def confusion(labels: np.ndarray, probs: np.ndarray, threshold: float = 0.5):
    """Counts of (true, predicted) on validation, calibrated probabilities at `threshold`."""
    plt = pyplot()
    y = np.asarray(labels) > 0.5
    p = np.asarray(probs) >= threshold
    cm = np.array([[np.sum(~y & ~p), np.sum(~y & p)], [np.sum(y & ~p), np.sum(y & p)]])
    fig, ax = plt.subplots(figsize=(3.6, 3.2), layout="constrained")
    ax.imshow(cm, cmap="Blues")
    for (i, j), v in np.ndenumerate(cm):
        ax.text(j, i, f"{v}", ha="center", va="center", color="k")
    names = ["not traversable", "traversable"]
    ax.set_xticks([0, 1], names, fontsize=7)
    ax.set_yticks([0, 1], names, fontsize=7, rotation=90, va="center")
    ax.set(xlabel=f"predicted (p >= {threshold:g})", ylabel="label")
    ax.set_title("validation, kept epoch", fontsize=8)
    return fig


def reliability(labels: np.ndarray, raw: np.ndarray, calibrated: np.ndarray, bins: int = 10):
    """Observed frequency against predicted probability, before and after calibration."""
    plt = pyplot()
    y = np.asarray(labels, np.float64)
    edges = np.linspace(0, 1, bins + 1)
    fig, ax = plt.subplots(figsize=(3.8, 3.4), layout="constrained")
    ax.plot([0, 1], [0, 1], color="0.6", lw=0.8)
    for probs, label in ((raw, "before"), (calibrated, "after")):
        idx = np.clip(np.digitize(probs, edges) - 1, 0, bins - 1)
        x = [probs[idx == b].mean() for b in range(bins) if np.any(idx == b)]
        f = [y[idx == b].mean() for b in range(bins) if np.any(idx == b)]
        ece = temperature_scaling.ece(probs, labels)
        ax.plot(x, f, "o-", label=f"{label} calibration (ECE {ece:.3f})")
    ax.set(xlabel="predicted P(traversable)", ylabel="observed frequency", xlim=(0, 1))
    ax.set(ylim=(0, 1))
    ax.legend(fontsize=7)
    return fig


def training_figures(
    history: list[dict], labels: np.ndarray, logits: np.ndarray, calibrated: np.ndarray, kept: int
) -> dict:
    """name -> figure, from the kept model's validation logits and their calibrated
    probabilities. A run with no epochs (the forest baseline) has no curves."""
    from krocktrav.learn.predictor import sigmoid

    out = {
        "confusion_matrix": confusion(labels, calibrated),
        "reliability": reliability(labels, sigmoid(logits), calibrated),
    }
    if history:
        out = {"curves": curves(history, kept)} | out
    return out
