"""Planner parameters chosen on the training maps (never on the test maps).

Tuning jobs (nav.navigate with tune=True) plan the training maps' pairs with every cost
variant of `plan.tune` and walk every plan open loop. Per map kind (network, terrain,
truth) and variant this fits the success model (Platt scaling of the maps' path
probability against what the walks achieved) and the threshold `min_success` that makes
the most right decisions (go and reach, or refuse and the walk would have failed), then
keeps the variant with the most right decisions. The result, `plan/tuning.json`, is what
every test-map plan reads; the whole sweep goes to MLflow (a `plan tuning` child run).
"""

from __future__ import annotations

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import read_json, write_json
from krocktrav.nav.bench import reliability
from krocktrav.nav.methods import maps_kind, tune_variants
from krocktrav.nav.planner import SuccessModel

# Where no tuning walk exists (training maps without pairs): say so, refuse below even odds.
DEFAULT_MIN_SUCCESS = 0.5
# Thresholds tried: a grid fine enough for the ~100 walks a default study tunes on.
THRESHOLDS = np.round(np.arange(0.05, 0.951, 0.025), 3)


def fit_platt(q: np.ndarray, hit: np.ndarray, l2: float = 1e-2) -> SuccessModel:
    """sigmoid(a + b logit q) fitted by maximum likelihood (a small ridge on a and b - 1
    keeps it finite when the walks separate perfectly)."""
    from scipy.optimize import minimize

    if len(q) == 0 or hit.min() == hit.max():
        return SuccessModel()
    z = np.log(np.clip(q, 1e-9, 1 - 1e-9) / (1 - np.clip(q, 1e-9, 1 - 1e-9)))

    def loss(w):
        s = w[0] + w[1] * z
        nll = np.logaddexp(0.0, s) - hit * s
        return nll.mean() + l2 * (w[0] ** 2 + (w[1] - 1.0) ** 2)

    w = minimize(loss, np.array([0.0, 1.0]), method="Nelder-Mead", options={"xatol": 1e-6}).x
    return SuccessModel(float(w[0]), float(w[1]))


def choose_threshold(pred: np.ndarray, hit: np.ndarray) -> tuple[float, float]:
    """The threshold with the most right decisions (the middle of the best run of
    thresholds, so that ties do not lean to one end); and that rate."""
    if len(pred) == 0:
        return 0.0, float("nan")
    right = np.array([((pred >= t) == hit.astype(bool)).mean() for t in THRESHOLDS])
    best = np.flatnonzero(right >= right.max() - 1e-12)
    return float(THRESHOLDS[best[len(best) // 2]]), float(right.max())


def tune(trial_files: list[str], cfg: dict) -> dict:
    """Per map kind: the sweep's table and the chosen cost, success model and threshold."""
    costs: dict[str, dict[int, dict]] = {}
    walks: dict[tuple[str, int], list[dict]] = {}
    for f in trial_files:
        t = read_json(f)
        if not t.get("tune"):
            raise DataError(f"{f}: not a tuning trials file (expected tune: true)")
        kind = maps_kind(t["method"])
        costs[kind] = dict(enumerate(tune_variants(cfg["plan"], kind)))
        for v in costs[kind]:  # every variant, also of a map without pairs
            walks.setdefault((kind, v), [])
        for tr in t["trials"]:
            if tr["variant"] not in costs[kind]:
                raise DataError(f"{f}: variant {tr['variant']} is not one of plan.tune's")
            walks[(kind, tr["variant"])].append(tr)
    methods, sweep = {}, []
    for kind in sorted({k for k, _ in walks}):
        best = None
        for v in sorted(v for k, v in walks if k == kind):
            ts = [t for t in walks[(kind, v)] if t.get("walked_outcome") is not None]
            q = np.array([t["path_probability"] for t in ts], float)
            hit = np.array([t["walked_outcome"] == "reached" for t in ts], float)
            model = fit_platt(q, hit)
            pred = model(q) if len(q) else q
            threshold, right = choose_threshold(pred, hit)
            row = {
                "kind": kind,
                "variant": v,
                "cost": costs[kind][v],
                "pairs": len(walks[(kind, v)]),
                "walks": len(ts),
                "reached": int(hit.sum()),
                "calibration": {"a": model.a, "b": model.b},
                "ece_raw": reliability(q, hit)["ece"],
                "ece": reliability(pred, hit)["ece"],
                "min_success": threshold,
                "right_decisions": right,
            }
            if not ts:  # nothing walked: no evidence, the default threshold
                row["min_success"], row["note"] = DEFAULT_MIN_SUCCESS, "no tuning walks"
            sweep.append(row)
            if best is None or (np.isfinite(right) and not right <= best["right_decisions"]):
                best = row
        keys = ("cost", "calibration", "min_success", "right_decisions", "ece", "walks")
        methods[kind] = {k: best[k] for k in keys} | {"variant": best["variant"]}
    return {"methods": methods, "sweep": sweep, "maps": sorted({f for f in trial_files})}


def run(cfg: dict, trial_files: list[str], out: str, study_json: str | None = None) -> dict:
    """`krocktrav plan-tune`: write plan/tuning.json; log the sweep to MLflow."""
    res = tune(trial_files, cfg)
    write_json(out, res)
    if study_json is not None:
        from krocktrav.nav import record

        record.log_tuning(res, out, study_json)
    return res
