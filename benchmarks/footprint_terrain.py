"""How far Krock's body leaves its patch on terrain, measured from the logged joint angles.

The patch extent is calibrated on flat ground (`krocktrav.sim.body.gait_footprint`,
`krocktrav.data.patches.geometry`). Here every labelled sample of a finished study is
checked on its own map: for each logged state in its window [t, t + window_s] (every
`--every-s` of simulated time), a kinematic-only PyBullet copy of Krock is set to the
logged base pose and joint positions, and every link's box (getAABB, the measure
gait_footprint takes) is read in the sample's patch frame (origin at the pose at t, u
along the heading the patch is oriented by, v to the left). Per sample: the body's
largest reach behind (-min u), ahead (max u) and sideways (max |v|) over the window.

    .venv/bin/python benchmarks/footprint_terrain.py --results results \
        [--maps 'eval_*' 'real_*'] [--samples-per-map 300] [--every-s 0.1] \
        [--doc docs/patches.md]

Without --maps: every map with results/sim/<map>/seed*.mcap and results/patches/<map>/.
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

from krocktrav.data.poses import read_mcap  # noqa: E402
from krocktrav.sim.robot import DEFAULT_URDF, resolve_urdf  # noqa: E402

TABLE = "footprint_terrain"
REACH = ("behind", "ahead", "side")


class KinematicKrock:
    """Krock's URDF in a DIRECT client that is never stepped: only placed and measured."""

    def __init__(self, urdf: str | Path = DEFAULT_URDF, joint_names: list[str] | None = None):
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        self.c = c = BulletClient(pybullet.DIRECT)
        self.body = c.loadURDF(
            str(resolve_urdf(urdf)), [0, 0, 1], flags=c.URDF_USE_INERTIA_FROM_FILE
        )
        n = c.getNumJoints(self.body)
        info = [c.getJointInfo(self.body, j) for j in range(n)]
        self.links = [c.getBodyInfo(self.body)[0].decode()] + [i[12].decode() for i in info]
        by_name = {i[1].decode(): i[0] for i in info}
        movable = [i[1].decode() for i in info if i[2] != c.JOINT_FIXED]
        self.joint_names = list(joint_names or movable)
        self.joint_ids = [by_name[nm] for nm in self.joint_names]
        self.hind = self.links.index("hind_girdle") - 1
        # PyBullet places the base by its COM; the logged pose is the front girdle's frame
        # origin (Krock.pose_floats), this offset away in the girdle's frame.
        self.com = np.array(c.getDynamicsInfo(self.body, -1)[3])

    def close(self) -> None:
        self.c.disconnect()

    def _place(self, ref: np.ndarray, orn) -> None:
        rot = np.array(self.c.getMatrixFromQuaternion(orn)).reshape(3, 3)
        self.c.resetBasePositionAndOrientation(self.body, (ref + rot @ self.com).tolist(), orn)

    def set_joints(self, q: np.ndarray, roll: float, pitch: float) -> float:
        """Set the joints; return the base yaw minus the body-axis yaw at this roll and pitch.

        The log holds the front girdle's roll and pitch but the yaw of the hind-to-front
        girdle line (Krock.pose): the girdle itself swings by tens of degrees with the
        spine. Turning the robot about world z shifts both yaws alike, so one placement
        at yaw 0 gives the difference."""
        c = self.c
        for j, v in zip(self.joint_ids, q, strict=True):
            c.resetJointState(self.body, j, float(v))
        self._place(np.zeros(3), c.getQuaternionFromEuler((roll, pitch, 0.0)))
        front = c.getBasePositionAndOrientation(self.body)[0]
        hind = c.getLinkState(self.body, self.hind, computeForwardKinematics=1)[0]
        return -math.atan2(front[1] - hind[1], front[0] - hind[0])

    def boxes(
        self, ref: np.ndarray, roll: float, pitch: float, axis_yaw: float, dyaw: float
    ) -> np.ndarray:
        """Every link's box (links, 2 (lo, hi), 2 (x, y)) with the pose reference at `ref`
        and the body axis at `axis_yaw` (joints as last set; `dyaw` from set_joints)."""
        c = self.c
        self._place(ref, c.getQuaternionFromEuler((roll, pitch, axis_yaw + dyaw)))
        return np.array(
            [
                [b[0][:2], b[1][:2]]
                for b in (c.getAABB(self.body, j) for j in range(-1, len(self.links) - 1))
            ]
        )


def window_states(
    log: pd.DataFrame, samples: pd.DataFrame, window_s: float, every_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """(sample index, log row) pairs: the states of each sample's episode in
    [t, t + window_s], the first of every `every_s` of simulated time from t."""
    pairs_s, pairs_r = [], []
    by_ep = {e: g for e, g in log.groupby("episode", sort=False)}
    for i, (ep, t0) in enumerate(zip(samples["episode"], samples["t"], strict=True)):
        g = by_ep[ep]
        t = g["t"].to_numpy()
        inside = (t >= t0 - 1e-6) & (t <= t0 + window_s + 1e-6)
        if not np.isclose(t[inside], t0, atol=1e-6).any():
            raise SystemExit(f"sample at episode {ep} t {t0} is not a logged pose")
        rows, tt = g.index.to_numpy()[inside], t[inside]
        bins = np.floor((tt - t0) / every_s + 1e-6).astype(np.int64)
        first = np.r_[True, bins[1:] != bins[:-1]]
        pairs_r.append(rows[first])
        pairs_s.append(np.full(int(first.sum()), i))
    return np.concatenate(pairs_s), np.concatenate(pairs_r)


def measure(
    log: pd.DataFrame,
    joint_names: list[str],
    samples: pd.DataFrame,
    window_s: float,
    every_s: float = 0.1,
    urdf: str | Path = DEFAULT_URDF,
) -> pd.DataFrame:
    """Per sample (rows of `samples`: episode, t, x, y, heading), the body's reach over its
    window in the patch frame: behind_m (-min u), ahead_m (max u), side_m (max |v|), the
    same at t alone (*_t0_m), the pose's own farthest advance along u and retreat behind
    t (advance_m, back_m), the rearmost link, and the window's largest body-axis turn
    from the heading, largest tilt and mean pitch (rad; pitch > 0 is nose down). `log`
    is one MCAP's read_mcap frame (the samples' seed)."""
    log = log.reset_index(drop=True)  # rows below are positions
    s_idx, rows = window_states(log, samples, window_s, every_s)
    x0, y0, h = (samples[k].to_numpy(float) for k in ("x", "y", "heading"))
    q = log[[f"q_{n}" for n in joint_names]].to_numpy(np.float64)
    st = {k: log[k].to_numpy(float) for k in ("x", "y", "z", "roll", "pitch", "yaw")}
    st["t"] = log["t"].to_numpy(float)
    n = len(s_idx)
    lo_u, hi_u, side = np.empty(n), np.empty(n), np.empty(n)
    rear_link = np.empty(n, np.int64)
    kk = KinematicKrock(urdf, joint_names)
    try:
        order = np.argsort(rows, kind="stable")  # each state's joints are set once
        last = -1
        for p in order:
            r, i = rows[p], s_idx[p]
            if r != last:
                dyaw = kk.set_joints(q[r], st["roll"][r], st["pitch"][r])
                last = r
            # The state in the sample's patch frame: turned by -heading about the pose at t.
            c, s = math.cos(h[i]), math.sin(h[i])
            dx, dy = st["x"][r] - x0[i], st["y"][r] - y0[i]
            ref = np.array([c * dx + s * dy, -s * dx + c * dy, st["z"][r]])
            b = kk.boxes(ref, st["roll"][r], st["pitch"][r], st["yaw"][r] - h[i], dyaw)
            lo_u[p], hi_u[p] = b[:, 0, 0].min(), b[:, 1, 0].max()
            side[p] = np.abs(b[:, :, 1]).max()
            rear_link[p] = int(np.argmin(b[:, 0, 0]))
        links = kk.links
    finally:
        kk.close()
    dx, dy = st["x"][rows] - x0[s_idx], st["y"][rows] - y0[s_idx]
    adv = dx * np.cos(h[s_idx]) + dy * np.sin(h[s_idx])
    turn = np.abs((st["yaw"][rows] - h[s_idx] + np.pi) % (2 * np.pi) - np.pi)
    tilt = np.arccos(np.clip(np.cos(st["roll"][rows]) * np.cos(st["pitch"][rows]), -1, 1))
    t0 = np.isclose(st["t"][rows], samples["t"].to_numpy(float)[s_idx], atol=1e-6)
    pair = pd.DataFrame(
        {
            "i": s_idx,
            "behind_m": -lo_u,
            "ahead_m": hi_u,
            "side_m": side,
            "advance_m": adv,
            "back_m": -adv,
            "turn": turn,
            "tilt": tilt,
            "pitch": st["pitch"][rows],
        }
    )
    g = pair.groupby("i")
    out = g[["behind_m", "ahead_m", "side_m", "advance_m", "back_m", "turn", "tilt"]].max()
    out["pitch_mean"] = g["pitch"].mean()
    out["states"] = g.size()
    first = pair[t0].set_index("i")
    for k in REACH:
        out[f"{k}_t0_m"] = first[f"{k}_m"]
    out["rear_link"] = [links[rear_link[j]] for j in pair.groupby("i")["behind_m"].idxmax()]
    out = out.reindex(range(len(samples)))
    return pd.concat([samples.reset_index(drop=True), out.reset_index(drop=True)], axis=1)


def _maps(results: Path) -> list[str]:
    return sorted(
        d.name
        for d in (results / "sim").iterdir()
        if any(d.glob("seed*.mcap")) and (results / "patches" / d.name / "samples.parquet").exists()
    )


def measure_map(
    results: Path, name: str, n: int, rng_seed: int, every_s: float
) -> tuple[pd.DataFrame, dict]:
    """A seeded subset of `n` of the map's samples, measured; and its geometry.json."""
    geo = json.loads((results / "patches" / name / "geometry.json").read_text())
    samples = pd.read_parquet(results / "patches" / name / "samples.parquet")
    rng = np.random.default_rng(rng_seed)
    pick = np.sort(rng.choice(len(samples), min(n, len(samples)), replace=False))
    samples = samples.iloc[pick].reset_index(drop=True)
    parts = []
    for seed, s in samples.groupby("seed", sort=True):
        log, meta = read_mcap(results / "sim" / name / f"seed{seed}.mcap")
        names = meta["robot"]["joint_names"]
        urdf = meta["robot"].get("urdf", DEFAULT_URDF)
        if not Path(urdf).is_absolute() and (ROOT / urdf).exists():
            urdf = ROOT / urdf
        parts.append(measure(log, names, s.reset_index(drop=True), geo["window_s"], every_s, urdf))
    return pd.concat(parts, ignore_index=True), geo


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
    """Square side in pixels that geometry() would cut for these reaches (odd, both sides
    rounded up, and wide enough for `side`)."""
    b, a = math.ceil(behind / res - 1e-9), math.ceil(ahead / res - 1e-9)
    a += (a + b) % 2
    p = b + a + 1
    while (p - 1) / 2 * res < side:
        p += 2
    return p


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
        raise SystemExit(f"{a.results}: no map has both sim/<map>/seed*.mcap and patches/<map>/")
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
