"""Metrics, models, the baseline, training, calibration, the sweep and selection."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import ROOT
from krocktrav import config as kconfig
from krocktrav.data.dataset import PatchSet, roles
from krocktrav.errors import KrockError
from krocktrav.files import write_npy
from krocktrav.learn import (
    baseline,
    metrics,
    models,
    predictor,
    selection,
    temperature_scaling,
    train,
)

SMALL = yaml.safe_load((ROOT / "tests/configs/small.yaml").read_text())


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
    assert m["f1"] == 0.5


def test_roles_keep_test_maps_out_of_training():
    names = ["train_a", "train_b", "eval_a", "real_q", "flat"]
    r = roles(names, {"train": ["train_*"], "test": ["eval_*", "real_*"], "validation": []})
    assert r == {"train": ["train_a", "train_b"], "validation": [], "test": ["eval_a", "real_q"]}
    r = roles(names, {"train": ["train_*"], "test": ["eval_*"], "validation": ["train_b"]}, "maps")
    assert r["train"] == ["train_a"] and r["validation"] == ["train_b"]
    with pytest.raises(ValueError, match="train_a"):
        roles(names, {"train": ["train_*"], "test": ["train_a"]})


def test_schema_model_names_equal_the_registry():
    schema = yaml.safe_load(kconfig.SCHEMA.read_text())
    assert set(schema["$defs"]["model"]["enum"]) == set(models.REGISTRY) | {baseline.NAME}
    assert kconfig.grid_axes()[:3] == ("model", "lr", "seed")  # as the schema says: slowest
    assert set(kconfig.grid_axes()) < set(kconfig.hyperparameters())


@pytest.mark.parametrize("name", sorted(models.REGISTRY))
def test_networks_give_one_logit_per_patch_and_features(name):
    m = models.build(name, 65).eval()
    x = models.to_input(np.zeros((3, 65, 65), np.float32))
    assert m(x).shape == (3,)
    assert m.features(x).ndim == 4  # the last conv feature map, for Grad-CAM
    with pytest.raises(ValueError, match="resnet9000"):
        models.build("resnet9000", 65)


def test_microresnet_family_differs_in_stem_and_se():
    p = {n: models.parameters(models.build(n, 65)) for n in models.REGISTRY if "micro" in n}
    assert p["microresnet7_se"] > p["microresnet7"] > p["microresnet3"]
    assert p["microresnet7_se"] - p["microresnet7"] == p["microresnet3_se"] - p["microresnet3"]


def test_hog_equals_scikit_image():
    from skimage.feature import hog

    rng = np.random.default_rng(0)
    x = rng.normal(0, 0.05, (40, 65, 65)).astype(np.float32)
    x[:10] = np.round(x[:10], 1)  # flat areas, zero gradients, ties
    x[10, :, 30:] += 0.2  # a wall
    ref = np.stack(
        [hog(p, orientations=9, pixels_per_cell=(16, 16), cells_per_block=(2, 2)) for p in x]
    )
    got = baseline.hog_features(x, 16, 9)
    assert got.shape == (40, 324)  # the wheeled-robot paper's 324 features
    np.testing.assert_allclose(got, ref, atol=1e-6)


def _toy(n, rng, p=33):
    """Patches with a wall ahead are not traversable; flat ones are."""
    x = rng.normal(0, 0.01, (n, p, p)).astype(np.float32)
    y = (rng.random(n) < 0.5).astype(np.float32)
    x[y == 0, :, 24:27] += 0.3
    return x, y


HP = {
    "epochs": 3,
    "tail_epochs": 1,
    "tail_lr_factor": 0.01,
    "batch_size": 32,
    "lr": 3e-3,
    "weight_decay": 0.0,
    "seed": 0,
    "patience": None,
    "augment": {"mirror": True, "noise_m": 0.002, "dropout_p": 0.3, "dropout_px": 6},
    "baseline": {"trees": 20, "min_samples_leaf": 1, "cell_px": 8, "orientations": 9},
}


def test_training_learns_and_is_deterministic():
    import torch

    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    xt, yt = _toy(256, rng)
    xv, yv = _toy(128, rng)
    hp = {**HP, "model": "cnn"}
    m1, best1, logits1 = train.fit(hp, xt, yt, xv, yv)
    m2, best2, logits2 = train.fit(hp, xt, yt, xv, yv)
    assert best1["val_auc"] > 0.95
    assert best1 == best2 and best1["epochs_run"] == 4
    np.testing.assert_array_equal(logits1, logits2)
    for a, b in zip(m1.state_dict().values(), m2.state_dict().values(), strict=True):
        assert torch.equal(a, b)


def test_early_stopping_keeps_the_best_epoch():
    rng = np.random.default_rng(1)
    xt, yt = _toy(64, rng)
    xv, yv = _toy(64, rng)
    yv = rng.permutation(yv)  # validation unrelated to the patches: no epoch is better
    hp = {**HP, "model": "cnn", "epochs": 6, "tail_epochs": 2, "patience": 1, "lr": 1e-6}
    _, best, _ = train.fit(hp, xt, yt, xv, yv)
    assert best["epochs_run"] < 8
    assert best["epochs_run"] == best["epoch"] + 2  # stopped one epoch after the best


def test_augmentation_mirror_noise_dropout():
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1, (200, 20, 20)).astype(np.float32)
    off = {"mirror": False, "noise_m": 0.0, "dropout_p": 0.0, "dropout_px": 5}
    np.testing.assert_array_equal(train.augment(x, off, rng), x)
    m = train.augment(x, {**off, "mirror": True}, np.random.default_rng(1))
    flipped = [np.array_equal(a, b[::-1]) for a, b in zip(m, x, strict=True)]
    same = [np.array_equal(a, b) for a, b in zip(m, x, strict=True)]
    assert all(f or s for f, s in zip(flipped, same, strict=True)) and 60 < sum(flipped) < 140
    d = train.augment(x, {**off, "dropout_p": 1.0}, np.random.default_rng(2))
    assert ((d == 0) & (x != 0)).sum(axis=(1, 2)).min() == 25  # one 5x5 square per patch
    n = train.augment(x, {**off, "noise_m": 0.1}, np.random.default_rng(3))
    assert 0.09 < float(np.std(n - x)) < 0.11


def test_temperature_scaling_fixes_overconfidence_and_keeps_ranking():
    rng = np.random.default_rng(0)
    z = rng.normal(0, 2, 5000)
    y = (rng.random(5000) < 1 / (1 + np.exp(-z))).astype(np.float32)
    over = 4 * z  # four times too confident
    t = temperature_scaling.fit_temperature(over, y)
    assert t == pytest.approx(4, rel=0.15)
    before = temperature_scaling.ece(predictor.sigmoid(over), y)
    after = temperature_scaling.ece(predictor.sigmoid(over / t), y)
    assert after < before / 3
    assert metrics.auc(y, predictor.sigmoid(over / t)) == pytest.approx(metrics.auc(y, over))
    assert temperature_scaling.fit_temperature(over, np.ones(5000)) == 1.0


def test_calibration_method_is_chosen_on_held_out_validation_runs():
    """choose() picks what the held-out log-loss asks for: nothing for calibrated logits, a
    temperature for overconfident ones, Platt's shift for a model optimistic throughout;
    the folds hold whole runs out, and the chosen method is then fitted on every run."""
    rng = np.random.default_rng(1)
    z = rng.normal(0, 2, 6000)
    y = (rng.random(6000) < 1 / (1 + np.exp(-z))).astype(np.float32)
    runs = np.repeat(np.arange(120), 50).astype(str)
    right = temperature_scaling.choose(z, y, runs)
    assert right["method"] == "none" and right["temperature"] == 1.0 and right["bias"] == 0.0
    assert set(right["cv"]) == set(temperature_scaling.METHODS) and right["folds"] == 5
    over = temperature_scaling.choose(3 * z, y, runs)
    assert over["method"] == "temperature" and over["temperature"] == pytest.approx(3, rel=0.15)
    optimistic = temperature_scaling.choose(2 * z + 1.5, y, runs)
    assert optimistic["method"] == "platt", optimistic["cv"]
    assert optimistic["temperature"] == pytest.approx(2, rel=0.15)
    assert optimistic["bias"] == pytest.approx(-0.75, abs=0.15)
    cv = optimistic["cv"]
    assert cv["platt"]["log_loss"] < cv["temperature"]["log_loss"] < cv["none"]["log_loss"]
    assert cv["platt"]["ece"] < cv["temperature"]["ece"]
    # Too few runs to hold any out: the temperature alone, fitted on all.
    few = temperature_scaling.choose(3 * z[:100], y[:100], np.zeros(100))
    assert few["method"] == "temperature" and few["cv"] == {} and few["folds"] == 1


def test_ece_of_perfect_and_constant_predictions():
    y = np.array([0, 1] * 500)
    assert temperature_scaling.ece(np.full(1000, 0.5), y) == pytest.approx(0.0)
    assert temperature_scaling.ece(np.full(1000, 0.9), y) == pytest.approx(0.4)


def test_the_ece_floor_is_what_perfect_calibration_shows_on_as_many_samples():
    """Labels drawn from the probabilities themselves: their ECE is the floor's, and the
    floor falls as samples grow (as 1 / sqrt(n)); certain predictions have none."""
    rng = np.random.default_rng(5)
    floors = {}
    for n in (600, 9600):
        p = rng.uniform(0.05, 0.95, n)
        measured = np.mean([temperature_scaling.ece(p, rng.random(n) < p) for _ in range(100)])
        floors[n] = temperature_scaling.ece_floor(p)
        assert floors[n] == pytest.approx(measured, rel=0.1)
    assert floors[600] == pytest.approx(4 * floors[9600], rel=0.25)
    assert 0.03 < floors[600] < 0.08  # a test map's size: 0.03 is below the noise
    assert temperature_scaling.ece_floor(np.array([0.0, 1.0, 1.0])) == 0.0
    assert temperature_scaling.ece_floor(p) == temperature_scaling.ece_floor(p)  # seeded


def test_weighted_average_precision_equals_sklearn_on_repeated_samples():
    from sklearn.metrics import average_precision_score

    rng = np.random.default_rng(3)
    y = rng.random(300) < 0.4
    s = np.round(rng.random(300), 2)
    w = rng.integers(0, 4, size=(5, 300))
    got = metrics.weighted_average_precision(y, s, w)
    for k in range(5):
        rep = np.repeat(np.arange(300), w[k])
        assert got[k] == pytest.approx(average_precision_score(y[rep], s[rep]), abs=1e-12)


def test_weighted_auc_equals_sklearn_on_repeated_samples():
    """Weights are repetitions: a weighted AUC equals the AUC of the samples repeated."""
    from sklearn.metrics import roc_auc_score

    rng = np.random.default_rng(3)
    y = rng.random(300) < 0.4
    s = np.round(rng.random(300), 2)  # ties included
    w = rng.integers(0, 4, size=(5, 300))
    got = metrics.weighted_auc(y, s, w)
    for k in range(5):
        rep = np.repeat(np.arange(300), w[k])
        assert got[k] == pytest.approx(roc_auc_score(y[rep], s[rep]), abs=1e-12)


def test_metrics_equal_sklearn_with_ties_and_say_nan_for_one_class():
    """The package's own AUC, average precision, curves and confusion counts (numpy only)
    are scikit-learn's, ties included."""
    from sklearn import metrics as skm

    rng = np.random.default_rng(5)
    y = rng.random(400) < 0.35
    s = np.round(rng.random(400) * 0.6 + 0.4 * y, 2)  # informative, with ties
    assert metrics.auc(y, s) == pytest.approx(skm.roc_auc_score(y, s), abs=1e-12)
    ap = metrics.average_precision(y, s)
    assert ap == pytest.approx(skm.average_precision_score(y, s), abs=1e-12)
    fpr, tpr = metrics.roc_curve(y, s)
    sk_fpr, sk_tpr, _ = skm.roc_curve(y, s, drop_intermediate=False)
    np.testing.assert_allclose(fpr, sk_fpr, atol=1e-12)
    np.testing.assert_allclose(tpr, sk_tpr, atol=1e-12)
    rec, prec = metrics.pr_curve(y, s)
    sk_prec, sk_rec, _ = skm.precision_recall_curve(y, s, drop_intermediate=False)
    # scikit-learn's runs from the lowest threshold up and ends at (recall 0, precision 1).
    np.testing.assert_allclose(rec, sk_rec[:-1][::-1], atol=1e-12)
    np.testing.assert_allclose(prec, sk_prec[:-1][::-1], atol=1e-12)
    m = metrics.summary(y, s, threshold=0.5)
    tn, fp, fn, tp = skm.confusion_matrix(y, s > 0.5, labels=[False, True]).ravel()
    assert (m["tn"], m["fp"], m["fn"], m["tp"]) == (tn, fp, fn, tp)
    assert m["f1"] == pytest.approx(skm.f1_score(y, s > 0.5))
    assert np.isnan(metrics.auc(np.ones(5, bool), s[:5]))
    assert np.isnan(metrics.average_precision(np.zeros(5, bool), s[:5]))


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
    # The evaluation stage's intervals are this bootstrap (one implementation, tested here).
    from krocktrav.learn import evaluate, predictor

    logits = s - 0.5
    calibrate = predictor.Predictor("x", {}, temperature=1.3, bias=-0.2).calibrated
    m, reps, probs = evaluate.score(y, logits, calibrate, runs, 1000, 0.5)
    assert (m["auc_lo"], m["auc_hi"]) == metrics.bootstrap_interval(y, probs, runs, seed=0)
    np.testing.assert_array_equal(probs, predictor.sigmoid(logits / 1.3 - 0.2))
    assert len(reps["auc"]) == 1000 and m["auc_lo"] < m["auc"] < m["auc_hi"]


def test_model_table_pairs_each_models_difference_from_the_selected_on_the_same_resamples():
    """Two models scored on the same runs of two maps: the difference of their mean test
    AUCs has an interval from the same resamples, narrower than either model's own, that
    holds the difference; the selected model's own difference is zero."""
    from krocktrav.learn import summary

    rng = np.random.default_rng(3)
    evaluations, boots = [], []
    for m in ("a", "b"):
        runs = np.repeat(np.arange(30), 20)
        y = rng.random(len(runs)) < np.repeat(rng.random(30), 20)
        base = y + rng.normal(0, 0.8, len(runs)) + np.repeat(rng.normal(0, 0.5, 30), 20)
        scores = {"sel": base, "other": base + rng.normal(0, 0.3, len(runs))}
        models = {}
        for name, sc in scores.items():
            reps = metrics.bootstrap_replicates(y, sc, runs, metrics.weighted_auc, 500, seed=0)
            models[name] = {"model": "cnn", "selected": name == "sel", "auc": metrics.auc(y, sc)}
            models[name] |= {k: 0.5 for k in summary.MEANS if k != "auc"}
            boots.append(
                pd.DataFrame(
                    {
                        "model": name,
                        "replicate": np.arange(500),
                        "auc": reps,
                        "average_precision": reps,
                        "map": m,
                    }
                )
            )
        evaluations.append({"map": m, "single_class": False, "models": models})
    table = summary.model_table(evaluations, pd.concat(boots), None).set_index("model_name")
    sel, other = table.loc["sel"], table.loc["other"]
    diff = other["paired_auc_minus_selected"]
    assert diff == pytest.approx(other["test_auc_mean"] - sel["test_auc_mean"])
    lo, hi = other["paired_auc_minus_selected_lo"], other["paired_auc_minus_selected_hi"]
    assert lo < diff < hi
    assert (hi - lo) < 0.5 * (sel["test_auc_mean_hi"] - sel["test_auc_mean_lo"])
    assert (sel["paired_auc_minus_selected_lo"], sel["paired_auc_minus_selected_hi"]) == (
        0.0,
        0.0,
    )


def _patch_dir(root, name, x, y, runs_of=16):
    d = root / "patches" / name
    d.mkdir(parents=True)
    write_npy(d / "patches.npy", x)  # with its checksum (read_npy checks it)
    n = len(x)
    s = pd.DataFrame(
        {
            "map": name,
            "seed": 0,
            "episode": np.arange(n) // runs_of,
            "t": np.arange(n) % runs_of * 0.1,
            "index": np.arange(n),
            "label": y.astype(np.int8),
        }
    )
    return d, s


@pytest.mark.parametrize("name", ["cnn", "hog_rf"])
def test_model_file_round_trip_through_the_predictor(tmp_path, name):
    """Every model, the baseline included, is written and read back through one interface
    with its calibration and geometry; the file loads with weights_only=True."""
    import torch

    rng = np.random.default_rng(0)
    x, y = _toy(300, rng)
    d, s = _patch_dir(tmp_path, "toy", x, y)
    tr, va = PatchSet(s.iloc[:200], [d]), PatchSet(s.iloc[200:], [d])
    geo = {"pixels": 33, "resolution_m": 0.02}
    hp = {**HP, "model": name}
    result, model = train.train_model(hp, 1, "cpu", tr, va, geo, tmp_path / "m/model.pt")
    again = predictor.load(tmp_path / "m/model.pt")
    assert again.name == name and again.geometry == geo
    assert again.temperature == pytest.approx(result["temperature"])
    assert again.bias == pytest.approx(result["bias"])
    assert again.calibration["method"] == result["method"] in temperature_scaling.METHODS
    p = again.predict(x[200:])
    np.testing.assert_allclose(p, model.predict(x[200:]))
    assert metrics.auc(y[200:], p) == pytest.approx(result["val_auc"])
    assert result["val_ece_after"] <= result["val_ece_before"] + 1e-9
    torch.load(tmp_path / "m/model.pt", weights_only=True)
    with pytest.raises(ValueError, match="geometry"):
        again.check_geometry({"pixels": 65}, "elsewhere")


def test_a_broken_model_file_is_named(tmp_path):
    bad = tmp_path / "model.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="model.pt"):
        predictor.load(bad)
    with pytest.raises(ValueError, match="does not exist"):
        predictor.load(tmp_path / "none.pt")


def test_subsample_keeps_whole_runs_nested_and_seeded():
    s = pd.DataFrame({"map": "a", "seed": 0, "episode": np.repeat(np.arange(50), 4)})
    ten = train.subsample_runs(s, 0.1, 0)
    thirty = train.subsample_runs(s, 0.3, 0)
    assert ten["episode"].nunique() == 5 and thirty["episode"].nunique() == 15
    assert (ten.groupby("episode").size() == 4).all()  # whole runs
    assert set(ten["episode"]) <= set(thirty["episode"])  # nested
    assert ten.equals(train.subsample_runs(s, 0.1, 0))
    assert not ten.equals(train.subsample_runs(s, 0.1, 1))


def test_a_held_out_model_leaves_out_every_sample_of_its_maps():
    s = pd.DataFrame({"map": ["a", "b", "c", "b"], "seed": 0, "episode": [0, 1, 2, 3]})
    kept = train.without_maps(s, ["b", "c"])
    assert kept["map"].tolist() == ["a"] and kept.index.tolist() == [0]
    assert train.without_maps(s, []) is s
    with pytest.raises(KrockError, match="small_bumsp hold no training sample"):
        train.without_maps(s, ["b", "small_bumsp"])
    assert len(train.without_maps(s, ["small_bumsp"], check=False)) == 4  # validation


def test_a_learning_curve_model_trains_for_as_many_steps_as_on_all_runs():
    """A share of the samples gets its epochs, tail and patience scaled up by the inverse
    share (the same optimizer steps); all of them, and the baseline, keep theirs."""
    hp = train.check_hyperparameters({**HP, "model": "cnn"})
    hp.update(epochs=2, tail_epochs=1, patience=3, batch_size=128)
    tenth = train.same_steps(hp, 17_368, 1_737)
    assert (tenth["epochs"], tenth["tail_epochs"], tenth["patience"]) == (20, 10, 30)
    assert {k: v for k, v in tenth.items() if k not in ("epochs", "tail_epochs", "patience")} == {
        k: v for k, v in hp.items() if k not in ("epochs", "tail_epochs", "patience")
    }
    steps = lambda h, n: (h["epochs"] + h["tail_epochs"]) * -(-n // h["batch_size"])  # noqa: E731
    # The same steps up to the last, partial batch of each epoch (420 against 408).
    assert steps(tenth, 1_737) == pytest.approx(steps(hp, 17_368), rel=0.05)
    assert train.same_steps(hp, 17_368, 17_368) == hp
    assert train.same_steps({**hp, "patience": None}, 100, 30)["patience"] is None
    rf = {**hp, "model": "hog_rf"}
    assert train.same_steps(rf, 100, 10) == rf


def test_sweep_grid_expands_in_order_and_counts_the_baseline_once():
    cfg = copy.deepcopy(SMALL)
    cfg["train"]["sweep"] = [
        {"model": ["cnn", "hog_rf"], "lr": [1e-3, 3e-3], "seed": [0, 1]},
        {"model": ["hog_rf"], "seed": [0]},  # already there
    ]
    points = kconfig.sweep_points(kconfig.validate(cfg))
    got = [(p["model"], p["lr"], p["seed"]) for p in points]
    assert got == [
        ("cnn", 1e-3, 0),
        ("cnn", 1e-3, 1),
        ("cnn", 3e-3, 0),
        ("cnn", 3e-3, 1),
        ("hog_rf", None, 0),  # the network keys of the baseline are null
        ("hog_rf", None, 1),
    ]
    assert all(set(p) == set(kconfig.hyperparameters()) for p in points)
    # Changing a network setting leaves the baseline's points as they are (no rerun).
    cfg["train"]["epochs"] = 7
    again = kconfig.sweep_points(kconfig.validate(cfg))
    assert again[4:] == points[4:] and again[0] != points[0]


@pytest.mark.parametrize(
    "sweep, expected",
    [
        ([{"model": ["resnet999"], "seed": [0]}], "key 'train.sweep.0.model.0'"),
        ([], "key 'train.sweep'"),
        ([{"model": ["cnn"], "lr": [], "seed": [0]}], "key 'train.sweep.0.lr'"),
        ([{"model": ["cnn"], "lr": [0.1]}], "'seed' is a required property"),
        ([{"lr": [0.1], "seed": [0]}], "'model' is a required property"),
        ([{"model": ["cnn"], "seed": [0], "momentum": [0.9]}], "train.sweep.0.momentum"),
    ],
)
def test_bad_sweeps_are_rejected_naming_the_key(sweep, expected):
    cfg = copy.deepcopy(SMALL)
    cfg["train"]["sweep"] = sweep
    with pytest.raises(kconfig.ConfigError, match=expected.replace(".", r"\.")):
        kconfig.validate(cfg)


def test_unknown_augmentation_is_rejected_naming_the_key():
    cfg = copy.deepcopy(SMALL)
    cfg["train"]["augment"] = {"blur": 1.0}
    with pytest.raises(kconfig.ConfigError, match=r"unknown key 'train\.augment\.blur'"):
        kconfig.validate(cfg)


def _point(name, model, seed, auc, lr=1e-3):
    hp = {**HP, "model": model, "seed": seed, "lr": lr}
    return {"name": name, "hyperparameters": hp, "val_auc": auc}


def test_selection_by_mean_over_seeds_and_a_tie_is_called_a_tie():
    points = [
        _point("p0", "cnn", 0, 0.90),
        _point("p1", "cnn", 1, 0.94),  # best single point, worse configuration
        _point("p2", "microresnet3", 0, 0.925),
        _point("p3", "microresnet3", 1, 0.93),
        _point("p4", "hog_rf", 0, 0.80),
    ]
    configs = selection.configurations(points)
    assert [c["points"] for c in configs] == [["p2", "p3"], ["p0", "p1"], ["p4"]]
    v = selection.verdict(configs)
    assert v["gap"] == pytest.approx(0.0075) and v["seed_spread"] == pytest.approx(0.04)
    assert v["tie"] is True and "tie" in v["note"]
    points[0]["val_auc"] = 0.70
    points[1]["val_auc"] = 0.71
    assert selection.verdict(selection.configurations(points))["tie"] is False


def test_select_writes_relative_paths_and_copies_the_best_seed(tmp_path):
    from krocktrav.files import read_json, write_json

    points = [_point("p0", "cnn", 0, 0.9), _point("p1", "cnn", 1, 0.95)]
    files, models_ = [], []
    for p in points:
        write_json(tmp_path / f"models/{p['name']}/metrics.json", p)
        (tmp_path / f"models/{p['name']}/model.pt").write_bytes(p["name"].encode())
        files.append(str(tmp_path / f"models/{p['name']}/metrics.json"))
        models_.append(str(tmp_path / f"models/{p['name']}/model.pt"))
    out = tmp_path / "models/selected.json"
    selection.select(files, models_, out, tmp_path / "models/selected/model.pt", tmp_path / "s.csv")
    chosen = read_json(out)
    assert chosen["point"] == "p1" and chosen["model"] == "models/selected/model.pt"
    assert (tmp_path / "models/selected/model.pt").read_bytes() == b"p1"
    assert "seed spread" in chosen["note"]
    assert pd.read_csv(tmp_path / "s.csv")["point"].tolist() == ["p0", "p1"]


def test_validation_by_maps_overlay_holds_out_whole_training_maps():
    from krocktrav.world import spec

    cfg = yaml.safe_load((ROOT / "config.yaml").read_text())
    over = yaml.safe_load((ROOT / "configs/validation_by_maps.yaml").read_text())
    for k, v in over.items():
        cfg[k] = {**cfg[k], **v} if isinstance(v, dict) else v
    cfg = kconfig.validate(cfg)
    names = list(spec.catalog(ROOT / cfg["maps_dir"]))
    r = roles(names, cfg["maps"], cfg["dataset"]["validation_by"])
    assert r["validation"] == sorted(over["maps"]["validation"])
    assert not set(r["validation"]) & set(r["train"]) and len(r["train"]) >= 20


def test_changed_bytes_in_a_model_file_are_an_error_naming_it(tmp_path):
    """torch.load accepts a file whose tensor bytes changed (no CRC check on that path): the
    model file's own checksum catches it, and the error names the file."""
    import torch

    from krocktrav.learn import predictor

    net = models.build("cnn", 33)
    geo = {"pixels": 33, "resolution_m": 0.04}
    path = tmp_path / "model.pt"
    torch.save(predictor.model_file("cnn", {}, geo, 1.0, {}, net=net), path)
    assert predictor.load(path).name == "cnn"
    data = bytearray(path.read_bytes())
    # The largest tensor's storage sits in the middle of the zip: change 64 bytes there.
    mid = len(data) // 2
    data[mid : mid + 64] = bytes(255 - b for b in data[mid : mid + 64])
    bad = tmp_path / "bad.pt"
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"bad\.pt: model file checksum mismatch"):
        predictor.load(bad)
