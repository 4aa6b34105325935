"""What the model looks at: Grad-CAM galleries on the test maps (docs/explain.md).

Four groups of test samples, chosen by a seeded draw: confident traversable, confident
not traversable, false positives and false negatives. Each gallery shows the patch in
height colours with the robot's pixel and heading, the heat map over it, the label, the
probability and the true advancement.

The heat map depends on the model's backend, found through the Predictor, never its name:

- a network (any torch module with a `features(x)` method returning its last
  convolutional feature map): Grad-CAM (captum's LayerGradCam) on the module that
  produces that map, for the predicted class (the logit for a traversable prediction, its
  negative otherwise), ReLU'd, upsampled to the patch and scaled to its maximum;
- the HOG + random-forest baseline: the forest's feature importances summed over the
  orientations and blocks of each HOG cell, the same map for every sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.data.dataset import PatchSet
from krocktrav.errors import DataError
from krocktrav.figures import pyplot, save_figure
from krocktrav.files import read_json, read_parquet, write_parquet

GROUPS = (
    "confident_traversable",
    "confident_not_traversable",
    "false_positives",
    "false_negatives",
)
TITLES = {
    "confident_traversable": "confident traversable",
    "confident_not_traversable": "confident not traversable",
    "false_positives": "false positives (predicted traversable, label not)",
    "false_negatives": "false negatives (predicted not traversable, label traversable)",
}


def pick(
    labels: np.ndarray, probs: np.ndarray, per_group: int, confident: float, seed: int
) -> dict[str, np.ndarray]:
    """Row indices of each group: up to `per_group` drawn at random (seeded) among the
    samples that qualify, sorted. Confident: p >= confident (traversable) or p <= 1 -
    confident (not); errors at the 0.5 decision threshold."""
    labels, probs = np.asarray(labels), np.asarray(probs)
    pred = probs >= 0.5
    masks = {
        "confident_traversable": (labels == 1) & (probs >= confident),
        "confident_not_traversable": (labels == 0) & (probs <= 1 - confident),
        "false_positives": (labels == 0) & pred,
        "false_negatives": (labels == 1) & ~pred,
    }
    rng = np.random.default_rng(seed)
    out = {}
    for g in GROUPS:  # one draw per group, in a fixed order
        idx = np.flatnonzero(masks[g])
        out[g] = np.sort(rng.choice(idx, min(len(idx), per_group), replace=False))
    return out


# --------------------------------------------------------------------------- heat maps


def features_module(net, pixels: int):
    """The submodule whose output is `net.features(x)`: the layer Grad-CAM attributes to
    (the outermost one, e.g. a Sequential, when several return the same tensor)."""
    import torch

    found, hooks = [], []
    for name, m in net.named_modules():
        if m is net:
            continue
        hooks.append(m.register_forward_hook(lambda mod, i, o, n=name: found.append((n, mod, o))))
    try:
        was = net.training
        net.eval()
        with torch.no_grad():
            x = torch.zeros(1, 1, pixels, pixels).contiguous(memory_format=torch.channels_last)
            feats = net.features(x)
        net.train(was)
    finally:
        for h in hooks:
            h.remove()
    same = [(n, m) for n, m, o in found if o is feats]
    if not same:
        raise DataError(
            f"model {type(net).__name__}: no submodule returns what features(x) returns "
            "(Grad-CAM needs the last convolutional layer as a module)"
        )
    return min(same, key=lambda nm: nm[0].count("."))[1]


def gradcam(net, patches: np.ndarray, sign: np.ndarray) -> np.ndarray:
    """Grad-CAM of (n, p, p) patches for the logit times `sign` (+1: evidence for
    traversable, -1: against), (n, p, p) in [0, 1], each scaled to its own maximum."""
    import torch
    from captum.attr import LayerAttribution, LayerGradCam

    from krocktrav.learn import models

    p = patches.shape[-1]
    layer = features_module(net, p)
    net.eval()
    cam = LayerGradCam(lambda x, s: net(x) * s, layer)
    x = models.to_input(np.ascontiguousarray(patches, np.float32))
    s = torch.as_tensor(np.asarray(sign, np.float32))
    a = cam.attribute(x, additional_forward_args=(s,), relu_attributions=True)
    a = LayerAttribution.interpolate(a.detach(), (p, p), interpolate_mode="bilinear")
    a = a[:, 0].float().numpy()
    peak = a.reshape(len(a), -1).max(axis=1)
    return a / np.where(peak > 0, peak, 1.0)[:, None, None]


def hog_cell_importance(
    importances: np.ndarray, pixels: int, cell_px: int, orientations: int
) -> np.ndarray:
    """Feature importances of a forest on HOG features (2x2-cell blocks, L2-Hys, the
    layout of skimage.feature.hog: blocks row-major, then cell row, cell column,
    orientation) summed per HOG cell, painted over a (pixels, pixels) patch (the
    rows and columns beyond the last whole cell hold NaN)."""
    cr = cc = pixels // cell_px
    per_block = 4 * orientations
    n_blocks = (cr - 1) * (cc - 1)
    imp = np.asarray(importances, np.float64)
    if cr < 2 or imp.shape != (n_blocks * per_block,):
        raise DataError(
            f"forest: {imp.shape[0]} feature importances do not match HOG of {pixels} px "
            f"patches in {cell_px} px cells with {orientations} orientations "
            f"({n_blocks * per_block} features)"
        )
    f = imp.reshape(cr - 1, cc - 1, 2, 2, orientations).sum(axis=4)
    cells = np.zeros((cr, cc))
    for dr in (0, 1):  # each block adds to its four cells
        for dc in (0, 1):
            cells[dr : dr + cr - 1, dc : dc + cc - 1] += f[:, :, dr, dc]
    out = np.full((pixels, pixels), np.nan)
    out[: cr * cell_px, : cc * cell_px] = np.kron(cells, np.ones((cell_px, cell_px)))
    return out


def heat_maps(model, patches: np.ndarray, probs: np.ndarray) -> tuple[np.ndarray, str]:
    """Per-sample heat maps of the model's backend and what they show."""
    forest = getattr(model, "forest", None)
    if forest is not None:
        b = model.hyperparameters.get("baseline", {})
        if not {"cell_px", "orientations"} <= set(b):
            raise DataError(
                f"model '{model.name}': a forest without its HOG settings (hyperparameters "
                "baseline.cell_px, baseline.orientations)"
            )
        one = hog_cell_importance(
            forest.feature_importances_, patches.shape[-1], b["cell_px"], b["orientations"]
        )
        one = one / np.nanmax(one)
        return np.broadcast_to(one, patches.shape), "forest feature importance per HOG cell"
    if not hasattr(getattr(model, "net", None), "features"):
        raise DataError(
            f"model '{model.name}': neither a forest nor a network with features(x); "
            "cannot explain it"
        )
    return gradcam(model.net, patches, np.where(probs >= 0.5, 1.0, -1.0)), (
        "Grad-CAM, last convolutional layer, predicted class"
    )


# --------------------------------------------------------------------------- galleries


def gallery(
    patches: np.ndarray,
    heat: np.ndarray,
    rows: pd.DataFrame,
    geometry: dict,
    title: str,
    what: str,
    path: str | Path,
    columns: int = 6,
) -> None:
    """One group's gallery PNG: patch in height colours, heat map over it, robot's pixel
    and heading, label, probability and advancement."""
    plt = pyplot()
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    n = len(patches)
    columns = max(1, min(columns, n))
    nrow = max(1, -(-n // columns))
    fig, axes = plt.subplots(
        nrow,
        columns,
        figsize=(max(1.9 * columns + 1.8, 8.0), 2.05 * nrow + 0.6),
        squeeze=False,
        layout="constrained",
    )
    res = geometry["resolution_m"]
    pc = geometry.get("pose_col", round(geometry["behind_m"] / res))
    pr = geometry.get("pose_row", (geometry["pixels"] - 1) // 2)
    p = geometry["pixels"]
    # Robot moving left to right: x metres ahead of the pose, y metres to its left.
    extent = (-pc * res, (p - 1 - pc) * res, -(p - 1 - pr) * res, pr * res)
    lim = max(float(np.abs(patches).max()) if n else 0.0, 0.05)
    heat_cmap = colormaps["inferno"]
    im = None
    for k, ax in enumerate(axes.flat):
        ax.set_xticks([])
        ax.set_yticks([])
        if k >= n:
            ax.axis("off")
            continue
        im = ax.imshow(patches[k], cmap="terrain", vmin=-lim, vmax=lim, extent=extent)
        # The heat map as colour whose opacity grows with it: low values leave the terrain.
        h = np.nan_to_num(heat[k], nan=0.0)
        rgba = heat_cmap(h)
        rgba[..., 3] = 0.75 * h
        ax.imshow(rgba, extent=extent)
        ax.plot(0, 0, "o", mfc="none", mec="cyan", ms=6)
        ax.annotate("", (0.25, 0), (0, 0), arrowprops={"arrowstyle": "->", "color": "cyan"})
        r = rows.iloc[k]
        ax.set_title(
            f"{r['map']}\n{'T' if r['label'] else 'N'}  p {r['probability']:.2f}  "
            f"adv {r['advancement']:.2f} m",
            fontsize=6.5,
        )
    if im is not None:
        fig.colorbar(im, ax=axes, shrink=0.7, label="height rel. pose (m)")
        heat_bar = ScalarMappable(Normalize(0, 1), heat_cmap)
        fig.colorbar(heat_bar, ax=axes, shrink=0.7, label="relative importance")
    fig.suptitle(
        f"{title}: {n} test samples\noverlay: {what}; robot at the circle heading right; "
        "T/N: labelled traversable or not; adv: true advancement",
        fontsize=8,
    )
    save_figure(fig, path, dpi=100)


def run(
    cfg: dict,
    model_path: str,
    test_parquets: list[str],
    patch_dirs: list[str],
    out_dir: str,
    samples_parquet: str,
) -> pd.DataFrame:
    """The four galleries (out_dir/<group>.png) of the selected model on the test maps and
    the table of the samples they show."""
    from krocktrav.learn import predictor

    ecfg = cfg["explain"]
    model = predictor.load(model_path)
    tables = [read_parquet(p) for p in test_parquets]
    s = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    if s.empty:
        raise DataError(f"explain: the test sets {test_parquets} hold no samples")
    for d in patch_dirs:
        model.check_geometry(read_json(Path(d) / "geometry.json"), d)
    test = PatchSet(s, patch_dirs)
    probs = model.predict(test.patches())
    chosen = pick(test.labels, probs, ecfg["per_group"], ecfg["confident"], ecfg["seed"])
    out = Path(out_dir)
    picked = []
    for g in GROUPS:
        idx = chosen[g]
        patches = test.patches(idx)
        rows = test.samples.iloc[idx][["map", "index", "label", "advancement"]].assign(
            probability=probs[idx], group=g
        )
        heat, what = heat_maps(model, patches, probs[idx]) if len(idx) else (patches, "")
        gallery(patches, heat, rows, model.geometry, TITLES[g], what, out / f"{g}.png")
        picked.append(rows)
    table = pd.concat(picked, ignore_index=True)
    table["map"] = table["map"].astype(str)
    write_parquet(samples_parquet, table.reset_index(drop=True))
    print(
        "explain: "
        + ", ".join(f"{g} {len(chosen[g])}" for g in GROUPS)
        + f" of {len(s)} test samples from {len(test_parquets)} maps"
    )
    return table
