"""Figures of issue 10 ("labels that tell the truth") from a finished study's results folder.

    python benchmarks/label_figures.py --results results [--replicate]

Prints, per map where it applies: how episodes ended (flips), the share of episodes that
start tilted, the spread of the pose yaw and of the stride-averaged heading against the
direction of travel, the windows reaching a flip and how they are labelled, kept samples
tilted past 1.4 rad, the ramp-in on the calibration map, the patch geometry, labels per
map, samples with off-map pixels and the selected model's error on them (with
--replicate also on the same patches cut with edge replication), and each test map's
AUC with its 95% bootstrap interval over runs and the runs that would make it +-0.03
(with --scaling also the half width on random subsets of the runs).

Reads only files every version of the pipeline writes (MCAP metadata, pose tables,
patch folders, dataset card, the selected model), so the same script measures a study
from before and after the change.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.data.advancement import advancement, heading, tilt
from krocktrav.learn.metrics import bootstrap_interval, run_ids, weighted_auc
from krocktrav.learn.sizing import runs_for

STRIDE_S = 1.25
TARGET_HALF_WIDTH = 0.03


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def episodes(results: Path) -> pd.DataFrame:
    """Every simulated episode (map, seed, episode, end_reason, end_s, spawn, settle_s)
    from MCAP metadata."""
    from mcap.reader import make_reader

    rows = []
    for mcap in sorted((results / "sim").glob("*/seed*.mcap")):
        with open(mcap, "rb") as f:
            meta = {m.name: json.loads(m.metadata["json"]) for m in make_reader(f).iter_metadata()}
        for e in meta["episodes"]:
            rows.append(
                {
                    "map": meta["job"]["map"],
                    "seed": meta["job"]["seed"],
                    "episode": e["episode"],
                    "end_reason": e["end_reason"],
                    "end_s": e["end_s"],
                    "spawn": meta["job"].get("spawn"),
                    "settle_s": meta["job"].get("settle_s"),
                }
            )
    return pd.DataFrame(rows)


def poses(results: Path, maps: list[str]) -> pd.DataFrame:
    cols = ["map", "seed", "episode", "t", "x", "y", "roll", "pitch", "yaw"]
    frames = [
        pd.read_parquet(p, columns=cols)
        for m in maps
        for p in sorted((results / "poses" / m).glob("seed*.parquet"))
    ]
    df = pd.concat(frames, ignore_index=True)
    df["map"] = df["map"].astype(str)
    return df


def travel_direction(df: pd.DataFrame, half_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Direction and length of the displacement from t - half_s to t + half_s (the
    nearest whole number of pose periods), NaN where the episode does not span it."""
    g = df.groupby(["map", "seed", "episode"], observed=True, sort=False)
    n = max(1, int(round(half_s / float(np.median(np.diff(df["t"].to_numpy()[:50]))))))
    dx = g["x"].shift(-n) - g["x"].shift(n)
    dy = g["y"].shift(-n) - g["y"].shift(n)
    return np.arctan2(dy, dx).to_numpy(), np.hypot(dx, dy).to_numpy()


def heading_spread(df: pd.DataFrame, from_s: float, min_stride_m: float = 0.1) -> dict:
    """Std and robust std (1.4826 MAD), in degrees, of the pose yaw and of the
    stride-averaged heading about the stride-centred direction of travel, on poses from
    `from_s` on that move at least `min_stride_m` per stride; and the std of their change
    from one 5 Hz sample to the next (what swings a patch's far edge)."""
    h = heading(df, STRIDE_S)
    travel, dist = travel_direction(df, STRIDE_S / 2)
    ok = (df["t"].to_numpy() >= from_s) & np.isfinite(travel) & (dist > min_stride_m)
    out = {"poses": int(ok.sum())}
    for name, v in (("yaw", df["yaw"].to_numpy()), ("heading", h)):
        d = np.degrees(_wrap(v[ok] - travel[ok]))
        out[f"{name}_std_deg"] = float(d.std())
        out[f"{name}_robust_std_deg"] = float(1.4826 * np.median(np.abs(d - np.median(d))))
        # Rows are in episode and time order, 10 poses = 0.2 s at 50 Hz; near an episode's
        # ends the travel direction is NaN, so a pair never spans two episodes.
        step = _wrap(v[10:] - v[:-10])[ok[10:] & ok[:-10]]
        out[f"{name}_5hz_step_std_deg"] = float(np.degrees(step).std())
    return out


def ramp_in(df: pd.DataFrame, window_s: float, stride_s: float) -> list[tuple]:
    """(from, to, mean advancement, windows) of the windows starting in each span of
    time: how far the robot walks while the gait ramps in and after."""
    df = df.assign(heading=heading(df, stride_s))
    adv = advancement(df, window_s, heading_col="heading")
    t = df["t"].to_numpy()
    out = []
    for lo, hi in ((1.0, 1.5), (1.5, 2.0), (2.0, 2.5), (2.5, math.inf)):
        m = (t >= lo) & (t < hi) & np.isfinite(adv)
        out.append((lo, hi, float(adv[m].mean()), int(m.sum())))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, type=Path)
    ap.add_argument("--calibration-map", default="flat")
    ap.add_argument("--window-s", type=float, default=2.0)
    ap.add_argument("--replicate", action="store_true", help="recut off-map test patches")
    ap.add_argument("--scaling", action="store_true", help="interval width on run subsets")
    a = ap.parse_args()
    r = a.results
    card = json.loads((r / "dataset/card.json").read_text())
    roles = card["roles"]
    study = roles["train"] + roles["validation"] + roles["test"]

    print(f"# label figures: {r}")
    ep = episodes(r)
    print("\n## episodes by end reason (per map)")
    tab = ep.pivot_table(index="map", columns="end_reason", values="episode", aggfunc="count")
    tab = tab.fillna(0).astype(int)
    tab["flip_share"] = (tab.get("flipped", 0) / tab.sum(axis=1)).round(3)
    print(tab.to_string())
    total = len(ep[ep["map"].isin(study)])
    flips = int((ep[ep["map"].isin(study)]["end_reason"] == "flipped").sum())
    print(f"study maps: {flips} of {total} episodes flipped ({flips / max(1, total):.1%})")

    df = poses(r, study)
    print("\n## episodes starting tilted > 0.3 rad (pose at the end of the settle, t = 1 s)")
    at1 = df[np.isclose(df["t"], 1.0)].assign(tilt=lambda d: tilt(d))
    share = at1.groupby("map")["tilt"].apply(lambda v: float((v > 0.3).mean()))
    spawn = ep.groupby("map")["spawn"].first()
    for m, v in share.items():
        print(f"{m:24s} {v:6.1%}  spawn {spawn.get(m)}")

    print("\n## heading against the stride-centred direction of travel (moving poses)")
    cal = poses(r, [a.calibration_map])
    for name, frame, stride_m in (
        ("calibration map", cal, 0.1),
        ("study maps, >= 0.1 m per stride", df, 0.1),
        ("study maps, >= 0.3 m per stride", df, 0.3),
    ):
        spread = heading_spread(frame, 2.5, stride_m)
        print(name, json.dumps({k: round(v, 2) for k, v in spread.items()}))

    print("\n## ramp-in on the calibration map: mean advancement over the window by start time")
    for lo, hi, mean, n in ramp_in(cal, a.window_s, STRIDE_S):
        print(f"t in [{lo}, {hi}): {mean:.3f} m ({n} windows)")
    calib = json.loads((r / "calibration.json").read_text())
    print(
        "calibration.json:",
        {k: calib.get(k) for k in ("mean_advancement_m", "max_advancement_m", "steady_start_s")},
    )

    print("\n## windows reaching a flip (5 Hz starts from t >= 1 s)")
    fl = ep[(ep["end_reason"] == "flipped") & ep["map"].isin(study)]
    sub = df.merge(fl[["map", "seed", "episode", "end_s"]], on=["map", "seed", "episode"])
    sub = sub[np.isclose((sub["t"] * 5) % 1, 0) | np.isclose((sub["t"] * 5) % 1, 1)]
    sub = sub[sub["t"] >= 1.0]
    reach = sub[sub["t"] + a.window_s > sub["end_s"] + 1e-9]
    thr = card["geometry"]["threshold_m"]
    last = (
        sub.sort_values("t").groupby(["map", "seed", "episode"], observed=True).tail(1)
    )  # the flip pose
    reach = reach.merge(
        last[["map", "seed", "episode", "x", "y"]].rename(columns={"x": "fx", "y": "fy"}),
        on=["map", "seed", "episode"],
    )
    to_flip = (reach["fx"] - reach["x"]) * np.cos(reach["yaw"]) + (
        reach["fy"] - reach["y"]
    ) * np.sin(reach["yaw"])
    print(
        f"{len(reach)} windows reach a flip; {float((to_flip <= thr).mean()):.1%} would be "
        f"not traversable by their displacement up to it (threshold {thr:.3f} m)"
    )

    print("\n## samples: labels, failure windows, off-map pixels, tilt")
    rows = []
    for m in study:
        d = r / "patches" / m
        s = pd.read_parquet(d / "samples.parquet")
        geo = json.loads((d / "geometry.json").read_text())
        rows.append(
            {
                "map": m,
                "samples": len(s),
                "traversable": int(s["label"].sum()),
                "not_traversable": int(len(s) - s["label"].sum()),
                "failure_windows": int(s["failure"].sum()) if "failure" in s else 0,
                "share": round(float(s["label"].mean()), 3),
                "runs": int(s[["seed", "episode"]].drop_duplicates().shape[0]),
                "with_outside_pixels": int((s["outside_fraction"] > 0).sum()),
                "dropped_off_map": int(geo["skipped"].get("patch_off_map", 0)),
            }
        )
    labels = pd.DataFrame(rows).set_index("map")
    print(labels.to_string())
    train = labels.loc[roles["train"]]
    print(
        f"training maps: {int(train['samples'].sum())} samples, "
        f"{int(train['not_traversable'].sum())} not traversable "
        f"({int(train['failure_windows'].sum())} failure windows)"
    )
    kept = pd.concat(
        [pd.read_parquet(p) for m in study for p in (r / "advancement" / m).glob("seed*.parquet")]
    )
    print(f"kept 50 Hz rows tilted > 1.4 rad: {int((tilt(kept) > 1.4).sum())} of {len(kept)}")
    g = json.loads((r / "dataset/geometry.json").read_text())
    pg = json.loads((r / "patches" / study[0] / "geometry.json").read_text())
    print(
        f"\n## patch geometry: {g['pixels']} x {g['pixels']} px, behind {g['behind_m']:.2f} m, "
        f"ahead {g['ahead_m']:.2f} m (required {pg['required_behind_m']:.3f} / "
        f"{pg['required_ahead_m']:.3f} m)"
    )

    print("\n## test maps: selected model, AUC [95% bootstrap over runs], off-map error")
    from krocktrav.data.dataset import PatchSet
    from krocktrav.learn import predictor

    model = predictor.load(r / "models/selected/model.pt")
    for m in roles["test"]:
        d = r / "patches" / m
        ps = PatchSet(r / f"dataset/test_{m}.parquet", [str(d)])
        p = model.predict(ps.patches())
        y = ps.labels.astype(bool)
        runs = run_ids(ps.samples)
        auc = float(weighted_auc(y, p, np.ones(len(y)))[0])
        lo, hi = bootstrap_interval(y, p, runs)
        half = (hi - lo) / 2
        n_runs = len(set(runs))
        need = runs_for(n_runs, half, TARGET_HALF_WIDTH) if np.isfinite(half) else None
        err = (p > 0.5) != y
        edge = ps.samples["outside_fraction"].to_numpy() > 0
        line = (
            f"{m:22s} AUC {auc:.3f} [{lo:.3f}, {hi:.3f}] +-{half:.3f} over {n_runs} runs "
            f"-> {need} runs for +-{TARGET_HALF_WIDTH}; error {err.mean():.3f}"
        )
        if edge.any():
            line += f"; off-map samples {int(edge.sum())}: error {err[edge].mean():.3f}"
            line += f" vs {err[~edge].mean():.3f} inside"
            if a.replicate:
                line += f"; edge-replicated: {_replicated_error(r, m, ps, edge, model):.3f}"
        print(line)
        if a.scaling:
            print("   half width by runs (random subsets, mean of 5):", _scaling(y, p, runs))


def _scaling(y: np.ndarray, p: np.ndarray, runs: np.ndarray) -> str:
    """The bootstrap half width on random subsets of the runs: does it shrink as
    1 / sqrt(runs)? (c = half width x sqrt(runs) should stay about constant.)"""
    rng = np.random.default_rng(0)
    names = np.unique(runs)
    out = []
    for k in sorted({len(names) // 4, len(names) // 2, 3 * len(names) // 4, len(names)}):
        if k < 5:
            continue
        widths = []
        for rep in range(5 if k < len(names) else 1):
            pick = np.isin(runs, rng.choice(names, k, replace=False))
            lo, hi = bootstrap_interval(y[pick], p[pick], runs[pick], seed=rep)
            widths.append((hi - lo) / 2)
        hw = float(np.nanmean(widths))
        out.append(f"{k} runs +-{hw:.3f} (c {hw * math.sqrt(k):.2f})")
    return "; ".join(out)


def _replicated_error(r: Path, m: str, ps, edge: np.ndarray, model) -> float:
    """Error on the off-map samples cut again with the map's edge replicated outward."""
    from krocktrav.data import patches as kp
    from krocktrav.world.heightmap import Heightmap

    geo_json = json.loads((r / "patches" / m / "geometry.json").read_text())
    geo = kp.PatchGeometry(
        geo_json["resolution_m"], geo_json["behind_m"], geo_json["ahead_m"], geo_json["pixels"]
    )
    hm = Heightmap.load(r / "terrain" / f"{m}.npy")
    s = ps.samples[edge]
    orient = s["heading"] if "heading" in s else s["yaw"]
    import cv2

    out = []
    heights = np.ascontiguousarray(hm.heights, np.float32)
    mats = kp.affine(hm, s["x"].to_numpy(), s["y"].to_numpy(), orient.to_numpy(), geo)
    h0 = hm.height_at(s["x"].to_numpy(), s["y"].to_numpy())
    for i in range(len(s)):
        w = cv2.warpAffine(
            heights,
            mats[i],
            (geo.pixels, geo.pixels),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REPLICATE,
        )
        out.append(w - h0[i])
    p = model.predict(np.stack(out).astype(np.float32))
    return float(((p > 0.5) != ps.labels[edge].astype(bool)).mean())


if __name__ == "__main__":
    main()
