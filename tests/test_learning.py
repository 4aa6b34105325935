"""Metrics, dataset roles, models and a deterministic training loop on CPU."""

from __future__ import annotations

import numpy as np
import pytest

from krocktrav.data.dataset import roles
from krocktrav.learn import metrics, models
from krocktrav.learn.train import fit


def test_auc_equals_pairwise_definition():
    rng = np.random.default_rng(0)
    y = rng.random(300) < 0.4
    s = np.round(rng.random(300) + 0.5 * y, 1)  # many ties
    pos, neg = s[y], s[~y]
    brute = ((pos[:, None] > neg[None, :]) + 0.5 * (pos[:, None] == neg[None, :])).mean()
    assert metrics.auc(y, s) == pytest.approx(brute)
    assert np.isnan(metrics.auc(np.ones(5), np.arange(5)))


def test_summary_confusion():
    m = metrics.summary(np.array([1, 1, 0, 0]), np.array([0.9, 0.2, 0.7, 0.1]))
    assert (m["tp"], m["fn"], m["fp"], m["tn"]) == (1, 1, 1, 1)
    assert m["precision"] == 0.5 and m["recall"] == 0.5 and m["accuracy"] == 0.5


def test_roles_keep_test_maps_out_of_training():
    names = ["train_a", "train_b", "eval_a", "real_q", "flat"]
    r = roles(names, {"train": ["train_*"], "test": ["eval_*", "real_*"], "validation": []})
    assert r == {"train": ["train_a", "train_b"], "validation": [], "test": ["eval_a", "real_q"]}
    r = roles(names, {"train": ["train_*"], "test": ["eval_*"], "validation": ["train_b"]}, "maps")
    assert r["train"] == ["train_a"] and r["validation"] == ["train_b"]
    with pytest.raises(ValueError, match="train_a"):
        roles(names, {"train": ["train_*"], "test": ["train_a"]})


@pytest.mark.parametrize("name", sorted(models.REGISTRY))
def test_models_give_one_logit_per_patch(name):
    m = models.build(name, 61)
    assert m(models.to_input(np.zeros((3, 61, 61), np.float32))).shape == (3,)
    with pytest.raises(ValueError, match="train.model"):
        models.build("resnet9000", 61)


def _toy(n, rng):
    """Patches with a wall ahead are not traversable; flat ones are."""
    x = rng.normal(0, 0.01, (n, 33, 33)).astype(np.float32)
    y = (rng.random(n) < 0.5).astype(np.float32)
    x[y == 0, :, 24:27] += 0.3
    return x, y


def test_training_learns_and_is_deterministic():
    import torch

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    xt, yt = _toy(256, rng)
    xv, yv = _toy(128, rng)
    hp = {"model": "cnn", "epochs": 3, "batch_size": 32, "lr": 3e-3, "weight_decay": 0.0, "seed": 0}
    m1, best1 = fit(hp, xt, yt, xv, yv)
    m2, best2 = fit(hp, xt, yt, xv, yv)
    assert best1["val_auc"] > 0.95
    assert best1 == best2
    for a, b in zip(m1.state_dict().values(), m2.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_weighted_auc_equals_sklearn_on_repeated_samples():
    """Weights are repetitions: a weighted AUC equals the AUC of the samples repeated."""
    rng = np.random.default_rng(3)
    y = rng.random(300) < 0.4
    s = np.round(rng.random(300), 2)  # ties included
    w = rng.integers(0, 4, size=(5, 300))
    got = metrics.weighted_auc(y, s, w)
    for k in range(5):
        rep = np.repeat(np.arange(300), w[k])
        assert got[k] == pytest.approx(metrics.auc(y[rep], s[rep]), abs=1e-12)


def test_bootstrap_over_runs_is_wider_than_over_samples_when_runs_are_alike_inside():
    """Each run is all-easy or all-hard: resampling runs sees that spread, and the interval
    holds the full-sample AUC."""
    rng = np.random.default_rng(0)
    runs = np.repeat(np.arange(40), 50)
    hard = np.repeat(rng.random(40) < 0.5, 50)
    y = rng.random(len(runs)) < 0.5
    s = np.where(hard, rng.random(len(runs)), y + rng.normal(0, 0.3, len(runs)))
    full = metrics.auc(y, s)
    lo, hi = metrics.bootstrap_interval(y, s, runs, seed=1)
    assert lo < full < hi
    lo_s, hi_s = metrics.bootstrap_interval(y, s, np.arange(len(runs)), seed=1)
    assert (hi - lo) > 1.5 * (hi_s - lo_s)
    assert np.isnan(metrics.bootstrap_interval(y, s, np.zeros(len(runs)))[0])
