"""The feature baseline `hog_rf`: HOG features (scikit-image) and a random forest
(scikit-learn), as in the wheeled-robot paper (324 HOG features, a forest of trees).

It is trained and evaluated through the same rules and model files as the networks: the
forest is stored with skops (a format that loads only the types it is told to trust,
unlike a pickle) inside the model file, and learn.predictor serves it behind the same
interface. Its logits are log-odds of the forest's vote share, so temperature scaling
calibrates it like a network.
"""

from __future__ import annotations

import numpy as np

NAME = "hog_rf"
# Vote shares are clipped before log-odds: a unanimous forest is not infinitely sure.
_EPS = 1e-3


def hog_features(
    patches: np.ndarray, cell_px: int, orientations: int, chunk: int = 256
) -> np.ndarray:
    """HOG of (n, p, p) height patches as scikit-image computes it (`skimage.feature.hog`
    with 2x2-cell blocks and L2-Hys; tests/test_learning.py checks equality), for all
    patches at once: scikit-image takes one image per call, ~1 ms each here, which made the
    baseline's features cost more than training a network.

    With p = 65 and 16 px cells: 4x4 cells, 3x3 blocks, 9 orientations = 324 features."""
    x = np.asarray(patches)
    n, rows, cols = x.shape
    cr, cc = rows // cell_px, cols // cell_px
    if cr < 2 or cc < 2:
        raise ValueError(f"patches of {rows}x{cols} px hold fewer than 2x2 HOG cells of {cell_px}")
    out = np.empty((n, (cr - 1) * (cc - 1) * 4 * orientations), np.float32)
    for b in range(0, n, chunk):
        out[b : b + chunk] = _hog(x[b : b + chunk].astype(np.float64), cell_px, orientations)
    return out


def _hog(x: np.ndarray, cell: int, orientations: int) -> np.ndarray:
    n, rows, cols = x.shape
    g_row, g_col = np.zeros_like(x), np.zeros_like(x)
    g_row[:, 1:-1] = x[:, 2:] - x[:, :-2]  # central differences, 0 on the border
    g_col[:, :, 1:-1] = x[:, :, 2:] - x[:, :, :-2]
    cr, cc = rows // cell, cols // cell
    sl = (slice(None), slice(0, cr * cell), slice(0, cc * cell))
    g_row, g_col = g_row[sl], g_col[sl]
    mag = np.hypot(g_col, g_row)
    # Unsigned orientation bins of equal width; each pixel votes its magnitude, no splitting.
    ori = np.rad2deg(np.arctan2(g_row, g_col)) % 180
    b = np.minimum((ori / (180.0 / orientations)).astype(np.int32), orientations - 1)
    cell_r = np.arange(cr * cell, dtype=np.int32) // cell
    cell_c = np.arange(cc * cell, dtype=np.int32) // cell
    idx = (np.arange(n, dtype=np.int32)[:, None, None] * cr + cell_r[:, None]) * cc + cell_c
    hist = np.bincount((idx * orientations + b).ravel(), mag.ravel(), n * cr * cc * orientations)
    hist = hist.reshape(n, cr, cc, orientations) / (cell * cell)
    eps = 1e-5
    blocks = []
    for r in range(cr - 1):
        for c in range(cc - 1):
            v = hist[:, r : r + 2, c : c + 2].reshape(n, -1)
            v = v / np.sqrt((v**2).sum(1, keepdims=True) + eps**2)
            v = np.minimum(v, 0.2)
            blocks.append(v / np.sqrt((v**2).sum(1, keepdims=True) + eps**2))
    return np.concatenate(blocks, axis=1)


def fit(hp: dict, x: np.ndarray, y: np.ndarray, threads: int):
    """A random forest on the HOG features of (n, p, p) patches `x` with labels `y`."""
    from sklearn.ensemble import RandomForestClassifier

    b = hp["baseline"]
    forest = RandomForestClassifier(
        n_estimators=b["trees"],
        min_samples_leaf=b["min_samples_leaf"],
        n_jobs=threads,
        random_state=hp["seed"],
    )
    forest.fit(hog_features(x, b["cell_px"], b["orientations"]), np.asarray(y).astype(np.int8))
    return forest


def logits(forest, hp: dict, patches: np.ndarray) -> np.ndarray:
    """Log-odds of the forest's traversable vote share for (n, p, p) patches."""
    b = hp["baseline"]
    f = hog_features(patches, b["cell_px"], b["orientations"])
    if len(f) == 0:
        return np.zeros(0, np.float32)
    proba = forest.predict_proba(f)
    cls = list(forest.classes_)
    p = proba[:, cls.index(1)] if 1 in cls else np.zeros(len(f))
    p = np.clip(p, _EPS, 1 - _EPS)
    return np.log(p / (1 - p)).astype(np.float32)


def dumps(forest) -> bytes:
    import skops.io as sio

    return sio.dumps(forest)


# The one type skops does not trust by default in a forest: its node storage, which a
# tampered file could point out of bounds. Our model files are our own outputs.
TRUSTED = ["sklearn.tree._tree.Tree"]


def loads(data: bytes):
    """The forest from skops bytes; any type beyond scikit-learn's defaults and TRUSTED is
    refused."""
    import skops.io as sio

    untrusted = set(sio.get_untrusted_types(data=data)) - set(TRUSTED)
    if untrusted:
        raise ValueError(f"forest holds untrusted types {sorted(untrusted)}")
    return sio.loads(data, trusted=TRUSTED)
