"""Simulation jobs: the episodes of one (map, seed) in one process, logged to one MCAP.

One terrain build serves every episode of the job (building a heightfield costs far more
than resetting the robot). Simulated time is the only clock: poses are sampled every
1 / pose_rate_hz simulated seconds and MCAP log times are simulated nanoseconds on a job
clock that lays the episodes end to end. See docs/formats.md for the file layout.
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import asdict, dataclass

import numpy as np

from krocktrav.errors import KrockError
from krocktrav.files import atomic_path
from krocktrav.sim import second_round
from krocktrav.sim.runlog import RunLog, code_version
from krocktrav.sim.session import malloc_for_big_allocations, open_session
from krocktrav.use.oriented_maps import OrientedMaps, load_dir
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)


@dataclass
class Episode:
    episode: int
    start_ns: int  # job clock
    x: float
    y: float
    yaw: float
    z: float
    end_s: float = 0.0
    end_reason: str = "time"  # one of topics.END_REASONS


def job_rng(map_name: str, seed: int) -> np.random.Generator:
    """Independent, reproducible stream per (map, seed), independent of Python's hash seed."""
    return np.random.default_rng([seed, zlib.crc32(map_name.encode())])


def spawn_poses(
    rng: np.random.Generator,
    hm: Heightmap,
    n: int,
    margin_m: float,
    strategy: str = "random",
    footprint_m: float = 0.6,
    flat_tolerance_m: float = 0.02,
    cell_jitter: tuple[float, float] = (0.0, 0.0),
    body_box_m: tuple[float, float, float] = (0.3, 0.3, 0.3),
) -> np.ndarray:
    """(n, 3) spawn poses x, y, yaw: at least `margin_m` from the edge, yaw uniform and
    drawn independently of the position (the prior work tied yaw to y). On a map with
    no-data cells, only places `footprint_m` away from every one.

    "flat" keeps only poses where the height under the whole body varies by at most
    `flat_tolerance_m`: the body is the rectangle `body_box_m` = (behind, ahead, half
    width) of the pose, turned to its yaw (`flat_under_body`). "cells" (probe maps)
    starts n episodes at each of the map's cells instead (`cell_poses`).
    """
    if strategy == "cells":
        return cell_poses(rng, hm, n, *cell_jitter)
    xmin, xmax, ymin, ymax = hm.bounds
    if xmax - xmin <= 2 * margin_m or ymax - ymin <= 2 * margin_m:
        raise KrockError(
            f"map {hm.meta.get('spec', '')} of {hm.size_m} m is too small for an "
            f"edge margin of {margin_m} m"
        )
    # No-data cells (imported DEMs): only places a footprint away from every one.
    clear = hm.clear_of_nodata(footprint_m)
    if strategy == "random" and clear is None:
        x = rng.uniform(xmin + margin_m, xmax - margin_m, n)
        y = rng.uniform(ymin + margin_m, ymax - margin_m, n)
    elif strategy in ("random", "flat"):
        ok = np.ones(hm.shape, bool) if clear is None else clear
        rows, cols = np.nonzero(ok)
        x_c, y_c = hm.origin[0] + cols * hm.resolution, hm.origin[1] + rows * hm.resolution
        inside = hm.distance_to_edge(x_c, y_c) >= margin_m
        rows, cols = rows[inside], cols[inside]
        if len(rows) == 0:
            raise KrockError(
                f"{hm.meta.get('spec', 'map')}: spawn '{strategy}' finds no ground"
                f"{' clear of no-data' * (clear is not None)} at least {margin_m} m from "
                "the edge"
            )
        if strategy == "random":
            x, y = _in_pixels(rng, hm, rows, cols, n, margin_m)
        else:
            return _flat_spawns(rng, hm, rows, cols, n, margin_m, body_box_m, flat_tolerance_m)
    else:
        raise KrockError(
            f"simulation.spawn is '{strategy}', expected 'random' or 'flat' ('cells' is for "
            "probe maps)"
        )
    yaw = rng.uniform(-np.pi, np.pi, n)
    return np.stack([x, y, yaw], axis=1)


def _in_pixels(rng, hm: Heightmap, rows, cols, n: int, margin_m: float):
    """n points in seeded picks of the given pixels, jittered within the pixel so that
    spawns are not on a grid."""
    xmin, xmax, ymin, ymax = hm.bounds
    pick = rng.integers(0, len(rows), n)
    x = hm.origin[0] + (cols[pick] + rng.uniform(-0.5, 0.5, n)) * hm.resolution
    y = hm.origin[1] + (rows[pick] + rng.uniform(-0.5, 0.5, n)) * hm.resolution
    return np.clip(x, xmin + margin_m, xmax - margin_m), np.clip(
        y, ymin + margin_m, ymax - margin_m
    )


def flat_under_body(
    hm: Heightmap, x, y, yaw, body_box_m: tuple[float, float, float], tolerance_m: float
) -> np.ndarray:
    """Per pose: does the height over the body's rectangle (behind, ahead, half width of
    the pose, turned to its yaw; sampled every map pixel) vary by at most `tolerance_m`?"""
    behind, ahead, half = body_box_m
    u, v = np.meshgrid(
        np.arange(-behind, ahead + 1e-9, hm.resolution),
        np.arange(-half, half + 1e-9, hm.resolution),
    )
    u, v = u.ravel(), v.ravel()
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    h = hm.height_at(x[:, None] + c * u - s * v, y[:, None] + s * u + c * v)
    return h.max(axis=1) - h.min(axis=1) <= tolerance_m


def _flat_spawns(rng, hm, rows, cols, n, margin_m, body_box_m, tolerance_m) -> np.ndarray:
    """Rejection sampling: seeded candidate poses (place and yaw) in rounds, kept in order
    while the ground under the whole body is flat."""
    kept: list[np.ndarray] = []
    have, tried = 0, 0
    for _ in range(50):
        k = max(16 * n, 256)
        x, y = _in_pixels(rng, hm, rows, cols, k, margin_m)
        yaw = rng.uniform(-np.pi, np.pi, k)
        ok = flat_under_body(hm, x, y, yaw, body_box_m, tolerance_m)
        tried += k
        kept.append(np.stack([x, y, yaw], axis=1)[ok][: n - have])
        have += len(kept[-1])
        if have == n:
            return np.concatenate(kept)
    behind, ahead, half = body_box_m
    raise KrockError(
        f"{hm.meta.get('spec', 'map')}: spawn 'flat' finds {have} of {n} poses in {tried} "
        f"tries whose ground varies by at most {tolerance_m} m under the body ({behind:.2f} m "
        f"behind, {ahead:.2f} m ahead, {half:.2f} m to either side), at least {margin_m} m "
        "from the edge; set 'spawn: random' in the spec"
    )


def cell_poses(
    rng: np.random.Generator, hm: Heightmap, n: int, jitter_m: float, jitter_rad: float
) -> np.ndarray:
    """(cells * n, 3) spawn poses of a probe map: n per cell at the spawn pose its sidecar
    records (cell-major: episode e walks cell e // n), each moved by a seeded uniform jitter
    of up to `jitter_m` in x and y and `jitter_rad` in yaw."""
    cells = hm.meta.get("cells")
    if not cells:
        raise KrockError(
            f"{hm.meta.get('spec', 'map')}: spawn 'cells' needs a map that lays out cells "
            "(family probe; its sidecar's 'cells')"
        )
    base = np.repeat([[c["spawn_x"], c["spawn_y"], c["yaw"]] for c in cells], n, axis=0)
    k = len(base)
    jitter = rng.uniform(-1.0, 1.0, (k, 3)) * [jitter_m, jitter_m, jitter_rad]
    return base + jitter


def job_spawns(
    cfg: dict,
    map_name: str,
    hm: Heightmap,
    seed: int,
    spawn: str,
    geometry: dict,
    acquisition: OrientedMaps | None = None,
) -> tuple[np.ndarray, float]:
    """The (episodes, 3) spawn poses and the episode length of one (map, seed) job: the
    same every time (job_rng), so that a job's episodes can be walked again (data.oracle).

    A probe map (its sidecar lays out cells): each job walks every cell once, in shorter
    episodes (config `probe`); with `acquisition` (a first-round model's oriented maps of
    the map: a second round's job, config `second_round`), where that model is uncertain;
    any other map takes the spawn strategy `spawn`."""
    sim = cfg["simulation"]
    probe = cfg["probe"] if "cells" in hm.meta else None
    if acquisition is not None and not probe:
        second = cfg["second_round"]
        spawns = second_round.uncertain_spawns(
            job_rng(map_name, seed),
            hm,
            acquisition,
            sim["episodes_per_job"],
            sim["spawn_margin_m"],
            second["top_fraction"],
            second["ahead_m"],
        )
        return spawns, sim["episode_s"]
    spawns = spawn_poses(
        job_rng(map_name, seed),
        hm,
        1 if probe else sim["episodes_per_job"],
        sim["spawn_margin_m"],
        "cells" if probe else spawn,
        footprint_m=geometry["length_m"],
        body_box_m=(
            geometry["tail_offset_m"],
            geometry["head_offset_m"],
            geometry["stance_half_width_m"],
        ),
        cell_jitter=(probe["jitter_m"], np.radians(probe["jitter_deg"])) if probe else (0, 0),
    )
    return spawns, probe["episode_s"] if probe else sim["episode_s"]


def start_episode(krock, hm: Heightmap, sim: dict, x: float, y: float, yaw: float) -> float:
    """Drop Krock at a spawn pose as a campaign episode starts; returns the drop height."""
    z = float(hm.height_at(x, y)) + krock.standing_height_m + sim["drop_height_m"]
    krock.reset(float(x), float(y), float(yaw), z)
    return z


def step_episode(krock, k: int, sim: dict) -> None:
    """Step k (k >= 1) of an episode at the pose rate: standing while it settles, then
    walking."""
    n_settle = int(round(sim["settle_s"] * sim["pose_rate_hz"]))
    (krock.hold if k <= n_settle else krock.step)(1.0 / sim["pose_rate_hz"])


def episode_end(pos, tilt: float, bounds: tuple, sim: dict) -> str | None:
    """Why a campaign episode ends at this state, or None: tipped over ("flipped": the
    body's up axis tilted from world z past `max_tilt_rad`, a fall in pitch or in roll) or
    within `edge_margin_m` of the map's `bounds` (xmin, xmax, ymin, ymax: "edge")."""
    if tilt > sim["max_tilt_rad"]:
        return "flipped"
    xmin, xmax, ymin, ymax = bounds
    if min(pos[0] - xmin, xmax - pos[0], pos[1] - ymin, ymax - pos[1]) < sim["edge_margin_m"]:
        return "edge"
    return None


def run_job(
    cfg: dict,
    map_name: str,
    heightmap_path: str,
    seed: int,
    out_mcap: str,
    spawn: str | None = None,
    acquisition_dir: str | None = None,
) -> None:
    """Simulate `episodes_per_job` episodes of one map and seed; write one MCAP atomically.

    `spawn` is the map's spawn strategy (its spec's `spawn` field); None takes the config's
    `simulation.spawn`. `acquisition_dir`: a first-round model's oriented maps of this map
    (a travmap folder): the spawns go where it is uncertain (`second_round`)."""

    malloc_for_big_allocations()
    sim = cfg["simulation"]
    hm = Heightmap.load(heightmap_path, nodata=True)
    spawn = spawn or sim["spawn"]

    session = open_session(hm, cfg["robot"], tiles=False)
    krock, robot_meta = session.krock, session.robot_meta()
    geometry = robot_meta["geometry"]

    acquisition = None if acquisition_dir is None else load_dir(acquisition_dir)
    spawns, episode_s = job_spawns(cfg, map_name, hm, seed, spawn, geometry, acquisition)
    spawn = "cells" if "cells" in hm.meta else spawn
    second = None
    if acquisition is not None:
        spawn = "uncertain"
        second = {
            **{k: cfg["second_round"][k] for k in second_round.DRAW_KEYS},
            "model": {
                k: acquisition.info.get("model", {}).get(k) for k in ("file", "sha256", "name")
            },
            **second_round.summary(acquisition, spawns, cfg["second_round"]["ahead_m"]),
        }
    dt = 1.0 / sim["pose_rate_hz"]
    n_steps = int(round(episode_s * sim["pose_rate_hz"]))
    ns_per_step = int(round(1e9 * dt))
    # Episodes sit end to end on the job clock, one step apart.
    episode_ns = (n_steps + 1) * ns_per_step

    episodes: list[Episode] = []
    with atomic_path(out_mcap) as tmp:
        runlog = RunLog(tmp)
        bounds = hm.bounds
        for ep, (x, y, yaw) in enumerate(spawns):
            z = start_episode(krock, hm, sim, x, y, yaw)
            episode = Episode(ep, ep * episode_ns, float(x), float(y), float(yaw), z)
            for k in range(n_steps + 1):
                if k > 0:
                    step_episode(krock, k, sim)
                t_ns = episode.start_ns + k * ns_per_step
                pos, _, tilt = runlog.state(krock, ep, k * dt, t_ns)
                episode.end_s = k * dt
                if end := episode_end(pos, tilt, bounds, sim):
                    episode.end_reason = end
                    break
            episodes.append(episode)
            log.info(
                "%s seed %d: episode %d/%d ended (%s) at %.2f s",
                map_name,
                seed,
                ep + 1,
                len(spawns),
                episode.end_reason,
                episode.end_s,
            )

        meta = runlog.meta
        meta(
            "job",
            {
                "map": map_name,
                "seed": seed,
                "heightmap": hm.describe(),
                "code_version": code_version(),
                "pose_rate_hz": sim["pose_rate_hz"],
                "episode_s": episode_s,
                "settle_s": sim["settle_s"],
                "spawn": spawn,
                "spawn_margin_m": sim["spawn_margin_m"],
                "edge_margin_m": sim["edge_margin_m"],
                "max_tilt_rad": sim["max_tilt_rad"],
                "drop_height_m": sim["drop_height_m"],
                **({"second_round": second} if second else {}),
            },
        )
        meta("robot", robot_meta)
        meta("physics", session.physics)
        meta("episodes", [asdict(e) for e in episodes])
        runlog.close()
    session.close()
