"""How far Krock's body reaches from its pose on terrain, rebuilt from the logged joints.

The patch must cover the ground the body stands on over the label's window. The flat
footprint (`sim.body.gait_footprint`, calibration.json) measures it on a plane only; on
terrain the body pitches, rolls, slides back and turns. Here, for a seeded sample of each
training map's windows, every logged state in [t, t + window_s] (one every `every_s` of
simulated time) is rebuilt in a kinematic-only PyBullet copy of Krock (the logged base
pose and joint positions, never stepped), and every link's box (getAABB, as
gait_footprint measures it) is read in the sample's patch frame (origin at the pose at t,
u along the heading the patch is oriented by, v to the left). Per sample: the body's
largest reach behind (-min u), ahead (max u) and sideways (max |v|) over the window.
`run` writes their `footprint.quantile` over all samples, which patches.geometry takes
where it exceeds the flat reach (docs/patches.md).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from krocktrav.errors import DataError
from krocktrav.files import read_parquet, write_json
from krocktrav.sim.robot import DEFAULT_URDF, resolve_urdf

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
            raise DataError(
                f"footprint: sample at episode {ep} t {t0} is not a logged pose of its log"
            )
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
    is the pose table of the samples' run (read_mcap or `krocktrav poses`)."""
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


def joint_names(log: pd.DataFrame, source: str) -> list[str]:
    """The logged joints (columns q_<joint>) of a pose table."""
    names = [c[2:] for c in log.columns if c.startswith("q_")]
    if not names:
        raise DataError(
            f"{source}: no joint columns (q_<joint>); a pose table of `krocktrav poses`?"
        )
    return names


def _pairs(poses: list[str], advancement: list[str]) -> dict[str, list[tuple[str, str]]]:
    """(poses, advancement) file pairs by map, matched on <map>/seed<k>.parquet."""
    by_key = {(Path(p).parent.name, Path(p).name): p for p in poses}
    out: dict[str, list[tuple[str, str]]] = {}
    for a in advancement:
        key = (Path(a).parent.name, Path(a).name)
        if key not in by_key:
            raise DataError(
                f"footprint: {a} has no pose table {key[0]}/{key[1]} among --poses "
                f"({len(poses)} files)"
            )
        out.setdefault(key[0], []).append((by_key[key], a))
    return out


def measure_sample(
    tables: list[tuple[str | Path, pd.DataFrame]],
    n: int,
    seed: int,
    window_s: float,
    every_s: float,
    urdf: str | Path,
) -> pd.DataFrame:
    """A seeded sample of `n` of the windows in `tables` (each a run's pose table and
    windows of that run: episode, t, x, y, heading), each measured over its window."""
    sizes = [len(t) for _, t in tables]
    total = sum(sizes)
    if total == 0:
        return pd.DataFrame()
    pick = np.sort(np.random.default_rng(seed).choice(total, min(n, total), replace=False))
    start = np.cumsum([0, *sizes])
    parts = []
    for k, (p, t) in enumerate(tables):
        rows = pick[(pick >= start[k]) & (pick < start[k + 1])] - start[k]
        if not len(rows):
            continue
        log = read_parquet(p)
        samples = t.iloc[rows].reset_index(drop=True)
        parts.append(measure(log, joint_names(log, str(p)), samples, window_s, every_s, urdf))
    return pd.concat(parts, ignore_index=True)


def measure_map(
    files: list[tuple[str, str]],
    n: int,
    seed: int,
    window_s: float,
    every_s: float,
    urdf: str | Path,
) -> pd.DataFrame:
    """A seeded sample of `n` of one map's labelled windows (its advancement tables), each
    measured over its window in its own run's pose table."""
    cols = ["map", "seed", "episode", "t", "x", "y", "heading", "failure"]
    tables = [(p, read_parquet(a, columns=cols)) for p, a in files]
    return measure_sample(tables, n, seed, window_s, every_s, urdf)


def reaches(m: pd.DataFrame, quantile: float) -> dict:
    """The `quantile` (and the maximum) of each reach over the samples of `m`."""
    out: dict = {"samples": int(len(m)), "states": int(m["states"].sum())}
    for k in REACH:
        v = m[f"{k}_m"].to_numpy(float)
        out[f"{k}_m"] = float(np.quantile(v, quantile))
        out[f"{k}_max_m"] = float(v.max())
    return out


def run(cfg: dict, poses: list[str], advancement: list[str], out: str) -> dict:
    """Measure the training maps' windows; write the quantile reaches (footprint.json).

    With `footprint.quantile` null nothing is measured and the patches keep the flat
    footprint."""
    fcfg = cfg["footprint"]
    window_s = cfg["advancement"]["window_s"]
    info: dict = {"quantile": fcfg["quantile"], "window_s": window_s, "every_s": fcfg["every_s"]}
    if fcfg["quantile"] is None:
        write_json(out, info)
        return info
    frames, per_map = [], {}
    for name, files in sorted(_pairs(poses, advancement).items()):
        m = measure_map(
            files,
            fcfg["samples_per_map"],
            fcfg["seed"],
            window_s,
            fcfg["every_s"],
            cfg["robot"]["urdf"],
        )
        if len(m):
            frames.append(m)
            per_map[name] = reaches(m, fcfg["quantile"])
    if not frames:
        raise DataError(
            f"footprint: no labelled window in any of {len(advancement)} advancement tables "
            f"({advancement[:3]} ...): nothing to measure"
        )
    every = pd.concat(frames, ignore_index=True)
    info.update(reaches(every, fcfg["quantile"]), maps=per_map)
    write_json(out, info)
    return info
