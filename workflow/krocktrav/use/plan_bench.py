"""The planning benchmark: seeded start/goal pairs, and the summary of the walked trials.

Pairs (per map, seeded by `plan.seed` and the map name): start and goal at least
`plan.edge_margin_m` inside the map, `min_distance_m`..`max_distance_m` apart, the first
and last `clear_m` of the line between them on ground whose terrain-only probability is
at least `easy_above` (room to turn: the gait cannot turn in place), the straight line
between them crossing ground below `hard_below` (so going straight is a real risk). The
start heading faces the goal, for every method. Hard ground is judged from geometry
(use.terrain_cost), never from the network, so the pairs do not favour the model.

Summary: per method and map, and per method over all maps: trials, reached, success
rate with its Wilson 95 % interval, and for the reached trials the walking time and
walked length with bootstrap 95 % intervals (over trials); outcome counts; and the paired
difference in success rate of each planned method against the straight line and of the
network against the terrain-only cost (bootstrap over pairs, same pairs for both).
"""

from __future__ import annotations

import csv
import math
import zlib

import numpy as np

from krocktrav.errors import DataError
from krocktrav.io import atomic_path, read_json, write_json
from krocktrav.sim.walk import OUTCOMES
from krocktrav.use.terrain_cost import terrain_probability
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


def _row(method: str, map_name: str, trials: list[dict], rng) -> dict:
    n = len(trials)
    ok = [t for t in trials if t["outcome"] == "reached"]
    lo, hi = wilson(len(ok), n)
    time_s = np.array([t["time_s"] for t in ok], float)
    walked = np.array([t["walked_m"] for t in ok], float)
    row = {
        "method": method,
        "map": map_name,
        "trials": n,
        "reached": len(ok),
        "success": len(ok) / n if n else None,
        "success_lo": lo,
        "success_hi": hi,
        "time_s": float(time_s.mean()) if len(ok) else None,
        "walked_m": float(walked.mean()) if len(ok) else None,
    }
    row["time_lo"], row["time_hi"] = _boot_mean(time_s, rng)
    row["walked_lo"], row["walked_hi"] = _boot_mean(walked, rng)
    for o in OUTCOMES:
        row[o] = sum(t["outcome"] == o for t in trials)
    return row


def _paired_gap(a: list[dict], b: list[dict], rng) -> dict | None:
    """Success of a minus success of b on the same (map, pair)s, bootstrap over pairs."""
    sa = {(t["map"], t["pair"]): t["outcome"] == "reached" for t in a}
    sb = {(t["map"], t["pair"]): t["outcome"] == "reached" for t in b}
    keys = sorted(set(sa) & set(sb))
    if not keys:
        return None
    d = np.array([float(sa[k]) - float(sb[k]) for k in keys])
    lo, hi = _boot_mean(d, rng)
    return {"pairs": len(keys), "gap": float(d.mean()), "gap_lo": lo, "gap_hi": hi}


def summarise(trial_files: list[str], out_json: str, out_csv: str) -> dict:
    """One table of every (method, map) and every method over all maps."""
    by: dict[str, list[dict]] = {}
    maps: dict[str, set] = {}  # every map of a method, also those without pairs
    for f in trial_files:
        t = read_json(f)
        if "trials" not in t or "method" not in t or "map" not in t:
            raise DataError(f"{f}: not a trials file (expected map, method, trials)")
        maps.setdefault(t["method"], set()).add(t["map"])
        for tr in t["trials"]:
            by.setdefault(t["method"], []).append({**tr, "map": t["map"]})
    rng = np.random.default_rng(0)
    rows = []
    for method in sorted(maps):
        trials = by.get(method, [])
        for map_name in sorted(maps[method]):
            rows.append(_row(method, map_name, [t for t in trials if t["map"] == map_name], rng))
        rows.append(_row(method, "all", trials, rng))
    gaps = {}
    for a, b in [(m, "straight") for m in sorted(maps) if m != "straight"] + [
        ("network", "terrain"),
        ("truth", "network"),
    ]:
        if a in by and b in by:
            gaps[f"{a}-{b}"] = _paired_gap(by[a], by[b], rng)
    summary = {"rows": rows, "paired_success_gap": gaps}
    write_json(out_json, summary)
    with atomic_path(out_csv) as tmp, open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["method"])
        w.writeheader()
        w.writerows(rows)
    return summary
