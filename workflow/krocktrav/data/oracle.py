"""The simulator's own ceiling: how repeatable are a test map's labels?

For a seeded sample of a test map's labelled poses (`oracle.poses_per_map`, half of each
campaign label where the map has them), each pose is simulated `oracle.repeats` more times,
each repeat with a seeded uniform jitter of up to `oracle.jitter_m` in x and y and
`oracle.jitter_deg` in heading and a shift of the gait's phase, and labelled as the
campaign's samples are: traversable iff it advanced more than the label threshold along the
heading over `advancement.window_s` and did not tip over. Two protocols (`oracle.protocol`):

- `walking` (the default): the campaign's own run, walked again. The pose's simulation job
  is replayed from its seed (sim.simulate.job_spawns: the same spawns, the same steps, every
  episode to its end as the campaign ran it, so that the physics is the campaign's to the
  bit), the whole state (physics and controller) is saved at each sampled pose, and each
  repeat restores it, moves the walking robot rigidly by the jitter, shifts its gait clock
  by up to `oracle.phase_strides` strides and walks the window. The replayed poses are
  checked against the logged ones (`replay_error_m`), and one restored branch without
  jitter is walked too (`replay_label`): a restored state continues deterministically but
  not to the bit (the solver's warm start is not saved), which is the floor of the noise.
- `dropped`: Krock dropped at the pose as nav.truth_maps does (sim.session.dropped_walk),
  the window starting after 1 + u strides (u uniform): the gait's phase is random, but the
  window starts 0.2-0.7 m ahead of the pose, from a standing start, which is another label
  (on the default study it equals the campaign's for about 78% of repeats).
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pandas as pd

from krocktrav.errors import DataError
from krocktrav.files import read_parquet, write_parquet

log = logging.getLogger(__name__)

# A replay further than this from a logged pose is another walk (the jitter is 2 cm); on
# the machine that simulated the campaign it is 0 to the bit.
REPLAY_TOLERANCE_M = 0.01
TEST_COLUMNS = {"index", "seed", "episode", "t", "x", "y", "heading", "label"}


def sample_poses(test: pd.DataFrame, n: int, rng: np.random.Generator) -> pd.DataFrame:
    """n rows of a test set in seeded random order: half of each label where the map has
    enough of both (the AUC needs both classes), the rest from the other label."""
    pos = test.index[test["label"].to_numpy() == 1].to_numpy()
    neg = test.index[test["label"].to_numpy() == 0].to_numpy()
    n = min(n, len(test))
    n_pos = min(len(pos), max(n // 2, n - len(neg)))
    picked = np.concatenate(
        [rng.choice(pos, n_pos, replace=False), rng.choice(neg, n - n_pos, replace=False)]
    )
    return test.loc[np.sort(picked)]


def _window(krock, sim: dict, window_s: float, heading: float) -> tuple[float, bool]:
    """Walk the label window from the current state at the pose rate: (advancement along
    `heading`, whether it tipped over on the way)."""
    dt = 1.0 / sim["pose_rate_hz"]
    p0, _, _ = krock.pose_floats()
    flipped = False
    for _ in range(int(round(window_s * sim["pose_rate_hz"]))):
        krock.step(dt)
        p1, _, tilt = krock.pose_floats()
        if tilt > sim["max_tilt_rad"]:
            flipped = True
            break
    return (p1[0] - p0[0]) * math.cos(heading) + (p1[1] - p0[1]) * math.sin(heading), flipped


def _walking(cfg, map_name, hm, poses, jitter, phase, spawn) -> dict:
    """The walking protocol (module docstring): per pose and repeat the advancement and
    the tip-over, per pose the replay's error and its unjittered branch."""
    from krocktrav.sim import robot
    from krocktrav.sim.session import open_session
    from krocktrav.sim.simulate import episode_end, job_spawns, start_episode, step_episode

    sim, window = cfg["simulation"], cfg["advancement"]["window_s"]
    rate = sim["pose_rate_hz"]
    n, r = phase.shape
    out = {
        "advancement": np.full((n, r), np.nan),
        "flipped": np.zeros((n, r), bool),
        "replay_error_m": np.full(n, np.nan),
        "replay_advancement": np.full(n, np.nan),
        "replay_flipped": np.zeros(n, bool),
    }
    seeds, episodes = poses["seed"].to_numpy(), poses["episode"].to_numpy()
    steps = np.rint(poses["t"].to_numpy() * rate).astype(int)
    heading = poses["heading"].to_numpy(np.float64)
    bounds = hm.bounds
    for seed in np.unique(seeds):
        # A fresh world per seed, as each campaign job had: PyBullet's state carries from
        # one episode into the next, so the job is replayed from its first episode.
        session = open_session(hm, cfg["robot"], tiles=False)
        krock = session.krock
        spawns, episode_s = job_spawns(
            cfg, map_name, hm, int(seed), spawn, session.robot_meta()["geometry"]
        )
        mine = np.flatnonzero(seeds == seed)
        branches = []
        for ep in range(int(episodes[mine].max()) + 1):
            want = {int(steps[i]): i for i in mine[episodes[mine] == ep]}
            last = int(round(episode_s * rate))
            last = min(last, max(want)) if ep == episodes[mine].max() else last
            start_episode(krock, hm, sim, *spawns[ep])
            for k in range(last + 1):
                if k > 0:
                    step_episode(krock, k, sim)
                pos, _, tilt = krock.pose_floats()
                if k in want:
                    i = want[k]
                    out["replay_error_m"][i] = math.hypot(
                        pos[0] - poses["x"].iloc[i], pos[1] - poses["y"].iloc[i]
                    )
                    branches.append((i, krock.snapshot()))
                if episode_end(pos, tilt, bounds, sim):  # where the campaign's ended
                    break
        # Branches after the main line: a restore would change what follows it.
        for i, snap in branches:
            krock.restore(snap)
            out["replay_advancement"][i], out["replay_flipped"][i] = _window(
                krock, sim, window, heading[i]
            )
            for j in range(r):
                krock.restore(snap)
                krock.displace(*jitter[i, j])
                krock.shift_gait(phase[i, j] / robot.STRIDE_HZ)
                out["advancement"][i, j], out["flipped"][i, j] = _window(
                    krock, sim, window, heading[i] + jitter[i, j, 2]
                )
            krock.forget(snap)
            log.info("%s seed %d: pose %d/%d, %d repeats", map_name, seed, i + 1, n, r)
        session.close()
    off = out["replay_error_m"] > REPLAY_TOLERANCE_M
    if off.any():
        i = int(np.flatnonzero(off)[0])
        raise DataError(
            f"{map_name}: the replay of seed {seeds[i]} episode {episodes[i]} is "
            f"{out['replay_error_m'][i]:.3f} m from the logged pose at t = "
            f"{poses['t'].iloc[i]} s (more than {REPLAY_TOLERANCE_M} m): the campaign was "
            "simulated with other code, settings or spawn strategy (--spawn)"
        )
    missing = np.isnan(out["replay_error_m"])
    if missing.any():
        i = int(np.flatnonzero(missing)[0])
        raise DataError(
            f"{map_name}: the replay of seed {seeds[i]} episode {episodes[i]} ended before "
            f"t = {poses['t'].iloc[i]} s, where the test set has a pose: the campaign was "
            "simulated with other code or settings"
        )
    return out


def _dropped(cfg, hm, poses, jitter, phase) -> dict:
    """The dropped protocol (module docstring)."""
    from krocktrav.sim.session import dropped_walk, open_session

    sim, window = cfg["simulation"], cfg["advancement"]["window_s"]
    session = open_session(hm, cfg["robot"], tiles=False)
    n, r = phase.shape
    adv, tilt = np.empty((n, r)), np.empty((n, r))
    base = poses[["x", "y", "heading"]].to_numpy(np.float64)
    for i in range(n):
        for j in range(r):
            adv[i, j], tilt[i, j] = dropped_walk(
                session.krock, hm, tuple(base[i] + jitter[i, j]), sim, window, 1.0 + phase[i, j]
            )
    session.close()
    return {"advancement": adv, "flipped": tilt >= sim["max_tilt_rad"]}


def repeat_poses(
    cfg: dict,
    map_name: str,
    hm,
    test: pd.DataFrame,
    threshold_m: float,
    spawn: str | None = None,
) -> pd.DataFrame:
    """Sample a test set's poses and simulate each `oracle.repeats` times (module
    docstring): one row per (pose, repeat). `spawn` is the map's spawn strategy (walking:
    the campaign's; None takes `simulation.spawn`)."""
    from krocktrav.sim.simulate import job_rng

    oc = cfg["oracle"]
    missing = TEST_COLUMNS - set(test.columns)
    if missing:
        raise DataError(f"test set of {map_name}: no column(s) {sorted(missing)}")
    rng = job_rng(map_name, oc["seed"])
    if oc["protocol"] == "walking":  # cheaper to replay (replay_episodes)
        test = test[test["episode"] < oc["replay_episodes"]]
    poses = sample_poses(test, oc["poses_per_map"], rng)
    n, r = len(poses), oc["repeats"]
    jitter = rng.uniform(-1.0, 1.0, (n, r, 3)) * [
        oc["jitter_m"],
        oc["jitter_m"],
        math.radians(oc["jitter_deg"]),
    ]
    if oc["protocol"] == "walking":
        phase = rng.uniform(-1.0, 1.0, (n, r)) * oc["phase_strides"]
        res = _walking(cfg, map_name, hm, poses, jitter, phase, spawn or cfg["simulation"]["spawn"])
    else:
        phase = rng.uniform(0.0, 1.0, (n, r))
        res = _dropped(cfg, hm, poses, jitter, phase)
    adv, flipped = res.pop("advancement"), res.pop("flipped")
    table = pd.DataFrame(
        {
            "map": map_name,
            "protocol": oc["protocol"],
            "index": np.repeat(poses["index"].to_numpy(), r),
            "seed": np.repeat(poses["seed"].to_numpy(), r),
            "episode": np.repeat(poses["episode"].to_numpy(), r),
            "t": np.repeat(poses["t"].to_numpy(), r),
            "campaign_label": np.repeat(poses["label"].to_numpy().astype(np.int8), r),
            "repeat": np.tile(np.arange(r), n),
            "dx": jitter[..., 0].ravel(),
            "dy": jitter[..., 1].ravel(),
            "dyaw": jitter[..., 2].ravel(),
            "phase_strides": phase.ravel(),
            "advancement": adv.ravel(),
            "flipped": flipped.ravel(),
            "label": ((adv > threshold_m) & ~flipped).ravel().astype(np.int8),
        }
    )
    if "replay_error_m" in res:
        ok = (res["replay_advancement"] > threshold_m) & ~res["replay_flipped"]
        table["replay_error_m"] = np.repeat(res["replay_error_m"], r)
        table["replay_advancement"] = np.repeat(res["replay_advancement"], r)
        table["replay_label"] = np.repeat(ok.astype(np.int8), r)
    return table


def resimulate(
    cfg: dict,
    map_name: str,
    heightmap: str,
    test_parquet: str,
    calibration: str,
    out: str,
    spawn: str | None = None,
) -> pd.DataFrame:
    """The `krocktrav oracle` command: `repeat_poses` of a test set, written atomically."""
    from krocktrav.data.calibration_file import load_calibration
    from krocktrav.data.patches import threshold_m
    from krocktrav.sim.session import malloc_for_big_allocations
    from krocktrav.world.heightmap import Heightmap

    malloc_for_big_allocations()
    thr = threshold_m(cfg["patches"], load_calibration(calibration))
    test = read_parquet(test_parquet)
    hm = Heightmap.load(heightmap, nodata=True)
    try:
        table = repeat_poses(cfg, map_name, hm, test, thr, spawn)
    except DataError as e:  # name the file the test set came from
        raise DataError(f"{test_parquet}: {e}") from None
    write_parquet(out, table)
    return table
