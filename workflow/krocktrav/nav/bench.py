"""The planning benchmark: seeded start/goal pairs, and the summary of the walked trials.

Pairs (per map, seeded by `plan.seed` and the map name): start and goal at least
`plan.edge_margin_m` inside the map, `min_distance_m`..`max_distance_m` apart, the first
and last `clear_m` of the line between them on ground whose terrain-only probability is
at least `easy_above` (room to turn: the gait cannot turn in place), the straight line
between them crossing ground below `hard_below` (so going straight is a real risk). The
start heading faces the goal, for every method. Hard ground is judged from geometry
(nav.terrain_cost), never from the network, so the pairs do not favour the model; and
the starts need only not be hard (easy_above = hard_below by default), so that the pairs
do not favour the geometry either, by leaving out the maps where it is wrong.

Feasibility reference: a pair is `feasible` when any walk of the benchmark reached its
goal (any method, refused plans walked for the record included): a walk is a proof. It
is `infeasible` when at least `plan.infeasible_walks` walks on different plans all
failed and none reached, and `unknown` otherwise (too few walks to say). Infeasible is
therefore "no policy we have gets there", a weaker claim than feasible: with the oracle
(`truth`, the simulator's own maps) among the methods it is the oracle's word too
(docs/planning.md says how sure each class is).

Summary, per method and map and per method over all maps: success on feasible pairs,
correct refusals on infeasible pairs (the robot said no: refused at the start, found no
path, or gave up while walking), false refusals (said no on a feasible pair), the score
"success plus correct refusal" over the pairs whose class is known, SPL (success weighted
by the straight line over the walked length), time to goal; Wilson 95 % intervals on
rates, bootstrap ones on means. Predicted against achieved success: the reliability
table (10 bins) and its ECE over every walk with a prediction. Paired differences of the
score and of success on the same pairs, bootstrap over pairs.
"""

from __future__ import annotations

import csv
import math
import zlib

import numpy as np

from krocktrav.errors import DataError
from krocktrav.files import atomic_path, read_json, write_json
from krocktrav.nav.terrain_cost import terrain_probability
from krocktrav.nav.walk import OUTCOMES
from krocktrav.world.heightmap import Heightmap

_BATCH = 4096  # candidate pairs drawn at a time
_MAX_DRAWS = 16  # batches before giving up (a map without hard ground has no pairs)
_BOOT = 2000  # bootstrap resamples


def pair_rng(map_name: str, seed: int) -> np.random.Generator:
    """Independent, reproducible stream per (map, seed), independent of Python's hash seed."""
    return np.random.default_rng([seed, zlib.crc32(map_name.encode()), 16])


def make_pairs(hm: Heightmap, map_name: str, pc: dict) -> dict:
    """`pairs_per_map` seeded pairs (fewer if the map has too few; the file says so)."""
    if pc["min_distance_m"] > pc["max_distance_m"]:
        raise DataError(
            f"plan.min_distance_m {pc['min_distance_m']} > plan.max_distance_m "
            f"{pc['max_distance_m']}"
        )
    p = terrain_probability(hm, pc["terrain"])
    p = np.where(np.isnan(p), 0.0, p)
    xmin, xmax, ymin, ymax = hm.bounds
    m = pc["edge_margin_m"]
    if xmax - xmin <= 2 * m or ymax - ymin <= 2 * m:
        raise DataError(
            f"map {map_name} of {hm.size_m} m is too small for plan.edge_margin_m = {m} m"
        )
    rng = pair_rng(map_name, pc["seed"])
    n_line = int(math.ceil(pc["max_distance_m"] / hm.resolution)) + 1
    t = np.linspace(0.0, 1.0, n_line)
    found: list[np.ndarray] = []
    for _ in range(_MAX_DRAWS):
        sx = rng.uniform(xmin + m, xmax - m, _BATCH)
        sy = rng.uniform(ymin + m, ymax - m, _BATCH)
        d = rng.uniform(pc["min_distance_m"], pc["max_distance_m"], _BATCH)
        a = rng.uniform(-np.pi, np.pi, _BATCH)
        gx, gy = sx + d * np.cos(a), sy + d * np.sin(a)
        inside = (gx >= xmin + m) & (gx <= xmax - m) & (gy >= ymin + m) & (gy <= ymax - m)
        lx = sx[:, None] + (gx - sx)[:, None] * t
        ly = sy[:, None] + (gy - sy)[:, None] * t
        c, r = hm.to_pixel(lx, ly)
        ny, nx = hm.shape
        ri = np.clip(np.rint(r), 0, ny - 1).astype(int)
        line = p[ri, np.clip(np.rint(c), 0, nx - 1).astype(int)]
        # Room to turn: the line's first and last clear_m on easy ground.
        clear = (t * d[:, None] <= pc["clear_m"]) | (t * d[:, None] >= d[:, None] - pc["clear_m"])
        easy = np.where(clear, line, 1.0).min(axis=1) >= pc["easy_above"]
        ok = inside & easy & (line.min(axis=1) < pc["hard_below"])
        found.extend(np.stack([sx, sy, gx, gy, line.min(axis=1)], 1)[ok])
        if len(found) >= pc["pairs_per_map"]:
            break
    pairs = []
    for i, (sx, sy, gx, gy, pmin) in enumerate(found[: pc["pairs_per_map"]]):
        yaw = math.atan2(gy - sy, gx - sx)
        pairs.append(
            {
                "pair": i,
                "start": [float(sx), float(sy), float(yaw)],
                "goal": [float(gx), float(gy)],
                "distance_m": float(math.hypot(gx - sx, gy - sy)),
                "line_min_terrain_probability": float(pmin),
            }
        )
    return {
        "map": map_name,
        "seed": pc["seed"],
        "requested": pc["pairs_per_map"],
        "found": len(pairs),
        "criteria": {
            k: pc[k]
            for k in (
                "min_distance_m",
                "max_distance_m",
                "edge_margin_m",
                "hard_below",
                "easy_above",
                "clear_m",
                "terrain",
            )
        },
        "pairs": pairs,
    }


def write_pairs(cfg: dict, map_name: str, heightmap: str, out: str) -> dict:
    res = make_pairs(Heightmap.load(heightmap), map_name, cfg["plan"])
    write_json(out, res)
    return res


# ------------------------------------------------------------------------ summary


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float | None, float | None]:
    """Wilson score interval of a binomial rate (None for n = 0)."""
    if n == 0:
        return None, None
    ph = k / n
    den = 1 + z * z / n
    mid = (ph + z * z / (2 * n)) / den
    half = z * math.sqrt(ph * (1 - ph) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def _boot_mean(v: np.ndarray, rng: np.random.Generator) -> tuple[float | None, float | None]:
    """Percentile bootstrap 95 % interval of a mean (None for fewer than 2 values)."""
    if len(v) < 2:
        return None, None
    means = v[rng.integers(0, len(v), (_BOOT, len(v)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(lo), float(hi)


SAID_NO = ("refused", "no_path", "gave_up")
ECE_BINS = 10
# (a, b) paired differences of the score, where both methods ran.
GAPS = [
    ("network", "terrain"),
    ("network", "straight"),
    ("network", "network_open"),
    ("terrain", "straight"),
    ("terrain", "terrain_open"),
    ("truth", "network"),
]


def feasibility(trials: list[dict], min_walks: int) -> dict:
    """Class of every (map, pair): feasible, infeasible or unknown, from all walks."""
    walks: dict[tuple, list] = {}
    for t in trials:
        key = (t["map"], t["pair"])
        walks.setdefault(key, [])
        if t.get("walked_outcome") is not None:
            walks[key].append(t["walked_outcome"])
    out = {}
    for key, w in walks.items():
        if "reached" in w:
            out[key] = "feasible"
        elif len(w) >= min_walks:
            out[key] = "infeasible"
        else:
            out[key] = "unknown"
    return out


def reliability(pred: np.ndarray, hit: np.ndarray, bins: int = ECE_BINS) -> dict:
    """Predicted against achieved success in equal-width bins, and the ECE."""
    if len(pred) == 0:
        return {"n": 0, "ece": None, "bins": []}
    idx = np.minimum((pred * bins).astype(int), bins - 1)
    rows, ece = [], 0.0
    for b in range(bins):
        m = idx == b
        if not m.any():
            continue
        p, h = float(pred[m].mean()), float(hit[m].mean())
        ece += m.sum() / len(pred) * abs(p - h)
        rows.append({"bin": b, "n": int(m.sum()), "predicted": p, "achieved": h})
    return {"n": int(len(pred)), "ece": float(ece), "bins": rows}


def _rate(k: int, n: int) -> dict:
    lo, hi = wilson(k, n)
    return {"k": k, "n": n, "rate": k / n if n else None, "lo": lo, "hi": hi}


def _score(t: dict, cls: str) -> float | None:
    """1 for the right outcome (reached a feasible goal, said no to an infeasible one)."""
    if cls == "feasible":
        return float(t["outcome"] == "reached")
    if cls == "infeasible":
        return float(t["outcome"] in SAID_NO)
    return None


def _row(method: str, map_name: str, trials: list[dict], classes: dict, rng) -> dict:
    cls = [classes[(t["map"], t["pair"])] for t in trials]
    feas = [t for t, c in zip(trials, cls, strict=True) if c == "feasible"]
    infeas = [t for t, c in zip(trials, cls, strict=True) if c == "infeasible"]
    ok = [t for t in trials if t["outcome"] == "reached"]
    scores = [s for t, c in zip(trials, cls, strict=True) if (s := _score(t, c)) is not None]
    spl = [
        (t["outcome"] == "reached") * t["distance_m"] / max(t["walked_m"] or 0.0, t["distance_m"])
        for t in feas
    ]
    walked = [
        t for t in trials if t.get("walked_outcome") and t.get("predicted_success") is not None
    ]
    rel = reliability(
        np.array([t["predicted_success"] for t in walked], float),
        np.array([t["walked_outcome"] == "reached" for t in walked], float),
    )
    time_s = np.array([t["time_s"] for t in ok], float)
    row = {
        "method": method,
        "map": map_name,
        "pairs": len(trials),
        "feasible": len(feas),
        "infeasible": len(infeas),
        "unknown": len(trials) - len(feas) - len(infeas),
        "reached": len(ok),
        "success": len(ok) / len(trials) if trials else None,
        "success_feasible": _rate(sum(t["outcome"] == "reached" for t in feas), len(feas)),
        "correct_refusal": _rate(sum(t["outcome"] in SAID_NO for t in infeas), len(infeas)),
        "false_refusal": _rate(sum(t["outcome"] in SAID_NO for t in feas), len(feas)),
        "score": _rate(int(sum(scores)), len(scores)),
        "spl": float(np.mean(spl)) if spl else None,
        "time_s": float(time_s.mean()) if len(ok) else None,
        "walked_m": float(np.mean([t["walked_m"] for t in ok])) if ok else None,
        "ece": rel["ece"],
        "reliability": rel,
        "replans": int(sum(len(t.get("replans") or []) for t in trials)),
    }
    row["spl_lo"], row["spl_hi"] = _boot_mean(np.array(spl, float), rng)
    row["time_lo"], row["time_hi"] = _boot_mean(time_s, rng)
    for o in OUTCOMES:
        row[o] = sum(t["outcome"] == o for t in trials)
    return row


def _paired(a: list[dict], b: list[dict], classes: dict, rng) -> dict | None:
    """Score and success on feasible pairs: a minus b on the same (map, pair)s."""
    sa = {(t["map"], t["pair"]): t for t in a}
    sb = {(t["map"], t["pair"]): t for t in b}
    keys = sorted(k for k in set(sa) & set(sb) if classes[k] != "unknown")
    if not keys:
        return None
    d = np.array([_score(sa[k], classes[k]) - _score(sb[k], classes[k]) for k in keys])
    fk = [k for k in keys if classes[k] == "feasible"]
    ds = np.array(
        [float(sa[k]["outcome"] == "reached") - float(sb[k]["outcome"] == "reached") for k in fk]
    )
    lo, hi = _boot_mean(d, rng)
    slo, shi = _boot_mean(ds, rng)
    return {
        "pairs": len(keys),
        "gap": float(d.mean()),
        "gap_lo": lo,
        "gap_hi": hi,
        "feasible_pairs": len(fk),
        "success_gap": float(ds.mean()) if len(ds) else None,
        "success_gap_lo": slo,
        "success_gap_hi": shi,
    }


def load_trials(trial_files: list[str]) -> tuple[dict, dict]:
    """Trials by method (each with its map; variant 0: a tuning job's sweep is nav.tune's),
    and the maps of each method (also those without pairs)."""
    by: dict[str, list[dict]] = {}
    maps: dict[str, set] = {}
    for f in trial_files:
        t = read_json(f)
        if "trials" not in t or "method" not in t or "map" not in t:
            raise DataError(f"{f}: not a trials file (expected map, method, trials)")
        maps.setdefault(t["method"], set()).add(t["map"])
        for tr in t["trials"]:
            if tr.get("variant", 0) != 0:
                continue
            by.setdefault(t["method"], []).append({**tr, "map": t["map"]})
    return by, maps


def summarise(trial_files: list[str], out_json: str, out_csv: str, min_walks: int = 3) -> dict:
    """One table of every (method, map) and every method over all maps."""
    by, maps = load_trials(trial_files)
    classes = feasibility([t for ts in by.values() for t in ts], min_walks)
    rng = np.random.default_rng(0)
    rows = []
    for method in sorted(maps):
        trials = by.get(method, [])
        for map_name in sorted(maps[method]):
            here = [t for t in trials if t["map"] == map_name]
            rows.append(_row(method, map_name, here, classes, rng))
        rows.append(_row(method, "all", trials, classes, rng))
    gaps = {f"{a}-{b}": _paired(by[a], by[b], classes, rng) for a, b in GAPS if a in by and b in by}
    counts = {
        c: sum(v == c for v in classes.values()) for c in ("feasible", "infeasible", "unknown")
    }
    summary = {
        "pairs": len(classes),
        "classes": counts,
        "min_walks_infeasible": min_walks,
        "rows": rows,
        "paired": gaps,
        "pair_classes": [
            {"map": m, "pair": p, "class": c} for (m, p), c in sorted(classes.items())
        ],
    }
    write_json(out_json, summary)
    flat = [flat_row(r) for r in rows]
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(flat[0]) if flat else ["method"])
        w.writeheader()
        w.writerows(flat)
    return summary


def flat_row(r: dict) -> dict:
    """A summary row for the CSV: rates as rate / lo / hi columns, no reliability table."""
    out = {}
    for k, v in r.items():
        if k == "reliability":
            continue
        if isinstance(v, dict):
            out[k], out[f"{k}_lo"], out[f"{k}_hi"] = v["rate"], v["lo"], v["hi"]
            out[f"{k}_n"] = v["n"]
        else:
            out[k] = v
    return out
