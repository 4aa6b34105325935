"""Grad-CAM galleries and the baseline's feature importances (krocktrav.use.explain), on
real networks of the registry, a network trained here, a random forest trained here."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from krocktrav.errors import DataError
from krocktrav.learn import models, predictor
from krocktrav.learn.predictor import Predictor
from krocktrav.use import explain

P = 67  # patch side of the study's geometry
GEOMETRY = {
    "resolution_m": 0.02,
    "behind_m": 0.4,
    "ahead_m": 0.92,
    "pixels": P,
    "pose_row": 33,
    "pose_col": 20,
}


def _blocks(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rough flat patches; half of them (label 0) hold a 20 cm block somewhere ahead.
    Returns patches, labels and the block masks."""
    rng = np.random.default_rng(seed)
    x = rng.normal(0, 0.01, (n, P, P)).astype(np.float32)
    labels = (np.arange(n) % 2).astype(np.int8)
    masks = np.zeros((n, P, P), bool)
    for i in np.flatnonzero(labels == 0):
        r, c = rng.integers(5, P - 17), rng.integers(30, P - 12)
        masks[i, r : r + 12, c : c + 8] = True
    x[masks] += 0.2
    return x, labels, masks


@pytest.fixture(scope="module")
def trained():
    """The wheeled-robot paper's CNN of the registry, trained here to find the block."""
    torch.manual_seed(0)
    x, y, _ = _blocks(128, 0)
    net = models.build("cnn", P).to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(net.parameters(), 5e-3)
    xt, yt = models.to_input(x), torch.as_tensor(y, dtype=torch.float32)
    for _ in range(6):
        for b in range(0, len(x), 16):
            opt.zero_grad()
            loss = torch.nn.functional.binary_cross_entropy_with_logits(
                net(xt[b : b + 16]), yt[b : b + 16]
            )
            loss.backward()
            opt.step()
    return Predictor("cnn", dict(GEOMETRY), 1.0, net.eval())


def test_groups_are_what_they_say_and_seeded():
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 2, 500)
    probs = rng.uniform(0, 1, 500)
    a = explain.pick(labels, probs, 12, 0.9, seed=3)
    assert a.keys() == set(explain.GROUPS)
    b, c = explain.pick(labels, probs, 12, 0.9, seed=3), explain.pick(labels, probs, 12, 0.9, 4)
    assert all(np.array_equal(a[g], b[g]) for g in a)
    assert any(not np.array_equal(a[g], c[g]) for g in a)
    for idx in a.values():
        assert len(idx) == 12 and len(set(idx)) == 12
    ct, cn = a["confident_traversable"], a["confident_not_traversable"]
    assert (labels[ct] == 1).all() and (probs[ct] >= 0.9).all()
    assert (labels[cn] == 0).all() and (probs[cn] <= 0.1).all()
    fp, fn = a["false_positives"], a["false_negatives"]
    assert (labels[fp] == 0).all() and (probs[fp] >= 0.5).all()
    assert (labels[fn] == 1).all() and (probs[fn] < 0.5).all()
    # Fewer candidates than asked: all of them.
    few = explain.pick(np.array([1, 0]), np.array([0.95, 0.6]), 12, 0.9, 0)
    assert [len(few[g]) for g in explain.GROUPS] == [1, 0, 1, 0]


@pytest.mark.parametrize("name", sorted(models.REGISTRY))
def test_every_registered_network_has_a_features_layer_grad_cam_can_use(name):
    torch.manual_seed(0)
    net = models.build(name, P).eval()
    layer = explain.features_module(net, P)
    seen = []
    h = layer.register_forward_hook(lambda m, i, o: seen.append(o))
    x = models.to_input(np.random.default_rng(0).normal(0, 0.05, (3, P, P)).astype(np.float32))
    with torch.no_grad():
        feats = net.features(x)
    h.remove()
    assert torch.equal(seen[0], feats)


def test_grad_cam_is_the_gradient_weighted_feature_map():
    """captum's Grad-CAM equals the textbook formula on a real MicroResNet."""
    torch.manual_seed(0)
    net = models.build("microresnet7_se", P).eval()
    x = np.random.default_rng(2).normal(0, 0.05, (4, P, P)).astype(np.float32)
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    got = explain.gradcam(net, x, sign)
    xt = models.to_input(x)
    feats = net.features(xt)
    feats.retain_grad()
    out = net.fc(feats.mean((2, 3)))[:, 0] * torch.as_tensor(sign, dtype=torch.float32)
    out.sum().backward()
    w = feats.grad.mean((2, 3), keepdim=True)
    cam = torch.relu((w * feats).sum(1, keepdim=True)).detach()
    cam = torch.nn.functional.interpolate(cam, (P, P), mode="bilinear")[:, 0].numpy()
    peak = cam.reshape(4, -1).max(1)
    want = cam / np.where(peak > 0, peak, 1)[:, None, None]
    assert got.shape == (4, P, P) and np.allclose(got, want, atol=1e-5)


def test_grad_cam_of_a_trained_network_points_at_the_obstacle(trained):
    x, y, masks = _blocks(64, 1)
    p = trained.predict(x)
    caught = (y == 0) & (p < 0.5)
    assert caught.sum() >= 20 and ((p >= 0.5) == (y == 1)).mean() > 0.9
    heat = explain.heat_maps(trained, x[caught], p[caught])[0]
    near = np.array(
        [
            (h * m).sum() / m.sum() > 2 * (h * ~m).sum() / (~m).sum()
            for h, m in zip(heat, masks[caught], strict=True)
        ]
    )
    # The evidence against traversable sits on the block, for nearly every such patch.
    assert near.mean() >= 0.8


def test_forest_importances_land_on_the_informative_hog_cell():
    from sklearn.ensemble import RandomForestClassifier

    cell_px, orient = 16, 9
    cr = P // cell_px  # 4 x 4 cells, 3 x 3 blocks
    rng = np.random.default_rng(0)
    n = 400
    feats = rng.uniform(0, 1, (n, cr - 1, cr - 1, 2, 2, orient))
    y = rng.integers(0, 2, n)
    # Only HOG cell (row 1, column 2) tells the label, through each of its four blocks.
    for br, bc, dr, dc in ((0, 1, 1, 1), (0, 2, 1, 0), (1, 1, 0, 1), (1, 2, 0, 0)):
        feats[:, br, bc, dr, dc, 4] = y + rng.normal(0, 0.1, n)
    forest = RandomForestClassifier(50, random_state=0).fit(feats.reshape(n, -1), y)
    imp = explain.hog_cell_importance(forest.feature_importances_, P, cell_px, orient)
    assert imp.shape == (P, P) and np.isnan(imp[-1, -1]) and np.isnan(imp[:, 64:]).all()
    per_cell = imp[:64:16, :64:16]
    assert np.unravel_index(np.argmax(per_cell), per_cell.shape) == (1, 2)
    assert per_cell[1, 2] > 0.5 * np.nansum(per_cell)
    with pytest.raises(DataError, match="do not match HOG"):
        explain.hog_cell_importance(forest.feature_importances_[:-1], P, cell_px, orient)
    # Behind the Predictor, found by its backend (a forest), whatever its name.
    model = Predictor("any name", dict(GEOMETRY), hyperparameters={"baseline": {}})
    model.forest = forest
    with pytest.raises(DataError, match="HOG settings"):
        explain.heat_maps(model, np.zeros((2, P, P), np.float32), np.zeros(2))
    model.hyperparameters["baseline"] = {"cell_px": cell_px, "orientations": orient}
    heat, what = explain.heat_maps(model, np.zeros((2, P, P), np.float32), np.zeros(2))
    assert "forest" in what and heat.shape == (2, P, P)
    assert np.nanmax(heat) == 1.0 and np.array_equal(heat[0], heat[1], equal_nan=True)


def test_a_model_without_features_is_refused():
    model = Predictor("mystery", dict(GEOMETRY), net=torch.nn.Linear(2, 1))
    with pytest.raises(DataError, match="neither a forest nor a network"):
        explain.heat_maps(model, np.zeros((1, P, P), np.float32), np.zeros(1))


def test_run_writes_four_galleries_and_their_samples(trained, tmp_path):
    from krocktrav.config import validate
    from krocktrav.files import write_json, write_npy, write_parquet

    x, y, _ = _blocks(120, 2)
    y[:12] = 1 - y[:12]  # wrong labels, so both kinds of error exist (6 each)
    d = tmp_path / "patches" / "blocks"
    write_npy(d / "patches.npy", x)
    s = pd.DataFrame(
        {
            "map": "blocks",
            "seed": 0,
            "episode": np.arange(len(x)),
            "t": 2.0,
            "advancement": np.where(y == 1, 0.6, 0.05),
            "label": y,
            "index": np.arange(len(x)),
        }
    )
    write_parquet(d / "samples.parquet", s.drop(columns="index"))
    write_json(d / "geometry.json", GEOMETRY)
    test = tmp_path / "test_blocks.parquet"
    write_parquet(test, s)
    model_path = tmp_path / "model.pt"
    torch.save(predictor.model_file("cnn", {}, GEOMETRY, 1.0, {}, net=trained.net), model_path)
    # Flat patches get p ~ 0.56 from this network: "confident" from 0.55 on.
    cfg = validate(
        {"maps": {"train": ["a"], "test": ["b"]}, "explain": {"per_group": 5, "confident": 0.55}}
    )
    out = tmp_path / "figures"
    table = explain.run(cfg, str(model_path), [str(test)], [str(d)], str(out), tmp_path / "s.pq")
    for g in explain.GROUPS:
        assert (out / f"{g}.png").read_bytes()[:4] == b"\x89PNG"
    # Every group is shown (5 each), confident ones included.
    assert table.groupby("group").size().to_dict() == {g: 5 for g in explain.GROUPS}
    back = pd.read_parquet(tmp_path / "s.pq")
    assert list(back.columns) == ["map", "index", "label", "advancement", "probability", "group"]
    fp = back[back["group"] == "false_positives"]
    assert len(fp) and (fp["label"] == 0).all() and (fp["probability"] >= 0.5).all()
    # Patches of another geometry than the model's are refused, naming the folder.
    write_json(d / "geometry.json", {**GEOMETRY, "pixels": 65})
    with pytest.raises(DataError, match="blocks"):
        explain.run(cfg, str(model_path), [str(test)], [str(d)], str(out), tmp_path / "s.pq")
