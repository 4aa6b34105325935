"""How far Krock's body leaves its patch on terrain, measured from the logged joint angles.

The patch extent is the flat-ground footprint (`krocktrav.sim.body.gait_footprint`)
widened to the reach measured the same way on the training maps (`krocktrav.data.footprint`,
`krocktrav.data.patches.geometry`). Here a sample of a finished study's labelled windows
is checked on its own map (the test maps: what the training maps' quantile covers there):
for each logged state in its window [t, t + window_s] (every `--every-s` of simulated
time), a kinematic-only PyBullet copy of Krock is set to the logged base pose and joint
positions, and every link's box (getAABB, the measure gait_footprint takes) is read in the
sample's patch frame (origin at the pose at t, u along the heading the patch is oriented
by, v to the left). Per sample: the body's
largest reach behind (-min u), ahead (max u) and sideways (max |v|) over the window.

    .venv/bin/python benchmarks/footprint_terrain.py --results results \
        [--maps 'eval_*' 'real_*'] [--samples-per-map 300] [--every-s 0.1] \
        [--doc docs/patches.md]

Without --maps: every map with results/poses/<map>/seed*.parquet and results/patches/<map>/.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "workflow"))

from krocktrav.data.footprint import REACH, measure_sample  # noqa: E402
from krocktrav.data.patches import geometry  # noqa: E402
from krocktrav.sim.robot import DEFAULT_URDF  # noqa: E402

TABLE = "footprint_terrain"


def _maps(results: Path) -> list[str]:
    return sorted(
        d.name
        for d in (results / "poses").iterdir()
        if any(d.glob("seed*.parquet"))
        and (results / "patches" / d.name / "samples.parquet").exists()
    )


def measure_map(
    results: Path, name: str, n: int, rng_seed: int, every_s: float
) -> tuple[pd.DataFrame, dict]:
    """A seeded subset of `n` of the map's patch samples, measured in their runs' pose
    tables (results/poses/); and the map's geometry.json."""
    geo = json.loads((results / "patches" / name / "geometry.json").read_text())
    samples = pd.read_parquet(results / "patches" / name / "samples.parquet")
    tables = [
        (results / "poses" / name / f"seed{seed}.parquet", s.reset_index(drop=True))
        for seed, s in samples.groupby("seed", sort=True)
    ]
    m = measure_sample(tables, n, rng_seed, geo["window_s"], every_s, DEFAULT_URDF)
    return m, geo


def summary(m: pd.DataFrame, geo: dict) -> dict:
    half = (geo["pixels"] - 1) / 2 * geo["resolution_m"]
    edge = {"behind": geo["behind_m"], "ahead": geo["ahead_m"], "side": half}
    out = {"samples": len(m)}
    for k in REACH:
        v = m[f"{k}_m"].to_numpy()
        out[f"{k}_beyond"] = float((v > edge[k]).mean())
        out[f"{k}_t0_beyond"] = float((m[f"{k}_t0_m"].to_numpy() > edge[k]).mean())
        for p in (95, 99):
            out[f"{k}_p{p}"] = float(np.percentile(v, p))
        out[f"{k}_max"] = float(v.max())
        out[f"{k}_edge"] = edge[k]
    return out


def _px(behind: float, ahead: float, side: float, res: float) -> int:
    """Square side in pixels that patches.geometry would cut for these reaches."""
    flat = {"behind_m": behind, "ahead_m": ahead, "left_m": side}
    return geometry(flat, {"max_advancement_m": 0.0}, res).pixels


def table(rows: dict[str, dict], geo: dict, every_s: float, n: int) -> str:
    res = geo["resolution_m"]
    e = rows["all"]
    head = (
        "| map | samples | beyond rear (at t) | beyond front | beyond side |"
        " behind p95 / p99 / max | ahead p95 / p99 / max | side p95 / p99 / max |\n"
        "|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for name, r in rows.items():
        cells = [f"**{name}**" if name == "all" else name, str(r["samples"])]
        cells.append(f"{100 * r['behind_beyond']:.1f}% ({100 * r['behind_t0_beyond']:.1f}%)")
        cells += [f"{100 * r[f'{k}_beyond']:.1f}%" for k in REACH[1:]]
        cells += [" / ".join(f"{r[f'{k}_{s}']:.3f}" for s in ("p95", "p99", "max")) for k in REACH]
        lines.append("| " + " | ".join(cells) + " |")
    cover = []
    for s, what in (("p99", "99%"), ("max", "100%")):
        b, a, w = e[f"behind_{s}"], e[f"ahead_{s}"], e[f"side_{s}"]
        cover.append(
            f"{what} of samples: {b:.3f} m behind, {a:.3f} m ahead, {w:.3f} m half width "
            f"({_px(b, a, w, res)} x {_px(b, a, w, res)} px at {res} m)"
        )
    return (
        f"Reaches in metres from the pose, in the patch frame, over each sample's "
        f"{geo['window_s']:g} s window (states every {every_s:g} s of simulated time, up to "
        f"{n} samples a map, seeded). The patch's edges: {e['behind_edge']:.2f} m behind, "
        f"{e['ahead_edge']:.2f} m ahead, {e['side_edge']:.2f} m half width "
        f"({geo['pixels']} x {geo['pixels']} px).\n\n" + "\n".join(lines) + "\n\n"
        f"A patch covering {cover[0]}; {cover[1]}."
    )


def causes(m: pd.DataFrame, geo: dict) -> str:
    """What the samples beyond the rear and front edges have in common, one line each."""
    front = m[m["ahead_m"] > geo["ahead_m"]]
    rear = m[m["behind_m"] > geo["behind_m"]]
    lines = []

    def share(mask) -> str:
        return f"{100 * mask.mean():.0f}%"

    def top(col: pd.Series, n: int = 3) -> str:
        return ", ".join(f"{k} {int(v)}" for k, v in col.value_counts().head(n).items() if v)

    if len(rear):
        at_t = rear["behind_t0_m"] > geo["behind_m"]
        back, turned = rear["back_m"] > 0.05, rear["turn"] > math.radians(30)
        lines.append(
            f"Beyond the rear edge ({len(rear)} samples): {share(at_t)} already at t; in "
            f"{share(back | turned)} the pose slides back more than 5 cm or the body axis "
            f"turns more than 30 deg from the heading within the window (of all samples "
            f"{share((m['back_m'] > 0.05) | (m['turn'] > math.radians(30)))}); "
            f"{share(rear['failure'])} are failure windows (all {share(m['failure'])}). "
            f"Rearmost link: {top(rear['rear_link'])}."
        )
    if len(front):
        down = front["pitch_mean"] > 0
        lines.append(
            f"Beyond the front edge ({len(front)} samples): {share(down)} pitch nose down "
            f"on average over the window (all {share(m['pitch_mean'] > 0)}; median "
            f"{np.degrees(front['pitch_mean'].median()):+.1f} deg against "
            f"{np.degrees(m['pitch_mean'].median()):+.1f}), {share(front['failure'])} are "
            f"failure windows, {share(front['tilt'] > math.radians(60))} tilt past 60 deg; "
            f"the pose advances {front['advance_m'].median():.3f} m (median; max "
            f"{front['advance_m'].max():.3f} m) against the calibrated flat "
            f"{geo['max_advancement_m']:.3f} m. Maps: {top(front['map'], 5)}."
        )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results", type=Path)
    p.add_argument(
        "--maps", nargs="*", help="names or patterns; default: every map with MCAPs and patches"
    )
    p.add_argument("--samples-per-map", type=int, default=300)
    p.add_argument("--every-s", type=float, default=0.1, help="state spacing in a window (s)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--doc", help="Markdown file with <!-- table:footprint_terrain --> markers")
    p.add_argument("--out", type=Path, help="also write every measured sample (Parquet)")
    a = p.parse_args()
    found = _maps(a.results)
    # Patterns as the config's maps lists have them ("eval_*"), quoted from the shell.
    names = (
        sorted({n for pat in a.maps for n in fnmatch.filter(found, pat) or [pat]})
        if a.maps
        else found
    )
    if not names:
        raise SystemExit(
            f"{a.results}: no map has both poses/<map>/seed*.parquet and patches/<map>/"
        )
    start = time.perf_counter()
    rows, frames, geo = {}, [], None
    for name in names:
        t0 = time.perf_counter()
        m, geo = measure_map(a.results, name, a.samples_per_map, a.seed, a.every_s)
        rows[name] = summary(m, geo)
        frames.append(m)
        took = time.perf_counter() - t0
        print(
            f"{name}: {len(m)} samples, {m['states'].sum()} states, {took:.1f} s", file=sys.stderr
        )
    every = pd.concat(frames, ignore_index=True)
    # Geometry is the study's (calibration.json), the same on every map.
    rows["all"] = summary(every, geo)
    why = causes(every, geo)
    text = table(rows, geo, a.every_s, a.samples_per_map)
    if why:
        text += "\n\n" + "\n".join(f"- {line}" for line in why.splitlines())
    print(text)
    took = time.perf_counter() - start
    print(f"\n{len(every)} samples, {every['states'].sum()} states in {took:.1f} s")
    if a.out:
        every.to_parquet(a.out)
    if a.doc:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from readme_tables import put_file

        put_file(a.doc, TABLE, text)


if __name__ == "__main__":
    main()
