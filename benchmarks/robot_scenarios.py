"""Climbing limits and the fall check of Krock's gait, from seeded PyBullet runs.

    python benchmarks/robot_scenarios.py [--gait normal] [--episodes 100]

Every obstacle is a 2 cm heightfield (the terrain representation the pipeline uses),
lying across the robot's path 1 m ahead of the front girdle. A run succeeds when the hind
girdle is 0.2 m past the obstacle's far edge within 25 s, on top of it (steps) or at
ground level (walls, gaps); a slope run succeeds when the hind girdle has climbed 2 m of
ramp. Prints a table of pass/fail per size and the limits, then the fall check: episodes
on flat ground and on 2 cm-grid random bumps with seeded spawn yaw.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from krocktrav.sim.robot import Krock, configure_physics
from krocktrav.world.heightfield import add_heightfield
from krocktrav.world.heightmap import Heightmap

RES = 0.02
OBSTACLE_X = 1.0  # world x of the obstacle's near edge; the robot starts at x = 0
X0, X1, Y0, Y1 = -1.0, 6.0, -1.5, 1.5
TIMEOUT_S = 25.0
FALL_RAD = 2.0  # |roll| or |pitch| of a girdle beyond this is a fall (as the data cleaning)


def _grid(x0=X0, x1=X1, y0=Y0, y1=Y1) -> tuple[np.ndarray, np.ndarray]:
    x = np.arange(x0, x1 + RES / 2, RES)
    y = np.arange(y0, y1 + RES / 2, RES)
    return np.meshgrid(x, y)


def terrain(kind: str, size: float, seed: int = 0) -> tuple[Heightmap, float]:
    """Heightmap of one scenario and the x the hind girdle must pass (or climb to)."""
    if kind == "bumps":  # random blocks 10 cm wide, `size` m peak to peak, on 10x10 m
        xx, _ = _grid(-5, 5, -5, 5)
        rng = np.random.default_rng(seed)
        coarse = rng.uniform(0, size, (xx.shape[0] // 5 + 2, xx.shape[1] // 5 + 2))
        h = np.kron(coarse, np.ones((5, 5)))[: xx.shape[0], : xx.shape[1]]
        return Heightmap(h.astype(np.float32), RES, (-5.0, -5.0)), math.inf
    xx, _ = _grid()
    h = np.zeros_like(xx)
    d = xx - OBSTACLE_X
    if kind == "step":  # a step up of `size` m, flat on top
        h[d >= 0] = size
        goal = OBSTACLE_X + 0.2
    elif kind == "wall":  # a 10 cm thick wall of height `size`
        h[(d >= 0) & (d < 0.1)] = size
        goal = OBSTACLE_X + 0.1 + 0.2
    elif kind == "slope":  # a ramp of `size` degrees
        h = np.clip(d, 0, None) * math.tan(math.radians(size))
        goal = OBSTACLE_X + 2.0 * math.cos(math.radians(size))
    elif kind == "gap":  # a 0.5 m deep trench `size` m wide
        h[(d >= 0) & (d < size)] = -0.5
        goal = OBSTACLE_X + size + 0.2
    else:
        raise ValueError(kind)
    return Heightmap(h.astype(np.float32), RES, (X0, Y0)), goal


def _tilted(c, k: Krock) -> bool:
    for link in (-1, k.link_index["hind_girdle"]):
        if link < 0:
            orn = c.getBasePositionAndOrientation(k.body)[1]
        else:
            orn = c.getLinkState(k.body, link)[1]
        r, p, _ = c.getEulerFromQuaternion(orn)
        if abs(r) > FALL_RAD or abs(p) > FALL_RAD:
            return True
    return False


@dataclass
class Run:
    kind: str
    size: float
    success: bool
    fell: bool
    seconds: float
    hind_x: float


def run_scenario(kind: str, size: float, gait: str = "normal", yaw: float = 0.0) -> Run:
    """Walk straight at the obstacle; stop at success, a fall, no progress, or timeout."""
    hm, goal = terrain(kind, size)
    c = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(c)
        add_heightfield(c, hm)
        k = Krock(c, gait=gait)
        k.reset(0.0, 0.0, yaw, k.standing_height_m + 0.03)
        k.hold(1.0)
        hind = k.link_index["hind_girdle"]
        best, best_t, t, fell, ok = -math.inf, 0.0, 0.0, False, False
        hx = c.getLinkState(k.body, hind)[0][0]
        while t < TIMEOUT_S:
            k.step(0.5)
            t += 0.5
            hx, _, hz = c.getLinkState(k.body, hind)[0]
            if _tilted(c, k):
                fell = True
                break
            if kind == "slope":
                ok = hx >= goal
            elif kind == "step":
                ok = hx >= goal and hz > size + 0.05
            else:
                ok = hx >= goal and hz > 0.05
            if ok:
                break
            if hx > best + 0.05:
                best, best_t = hx, t
            elif t - best_t > 6.0:  # stuck
                break
        return Run(kind, size, ok and not fell, fell, t, hx)
    finally:
        c.disconnect()


def fall_episode(seed: int, gait: str = "normal", bumps: float = 0.0, seconds: float = 10.0):
    """One seeded episode: random spawn yaw, 0.3 m drop, walk; returns (fell, distance)."""
    rng = np.random.default_rng(seed)
    yaw = float(rng.uniform(-np.pi, np.pi))
    c = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(c)
        if bumps > 0:
            add_heightfield(c, terrain("bumps", bumps, seed)[0])
        else:
            c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        k = Krock(c, gait=gait)
        k.reset(0.0, 0.0, yaw, k.standing_height_m + bumps + 0.3)
        k.hold(1.0)
        p0 = k.pose()[0]
        for _ in range(int(seconds / 0.5)):
            k.step(0.5)
            if _tilted(c, k):
                return True, float(np.linalg.norm(k.pose()[0][:2] - p0[:2]))
        return False, float(np.linalg.norm(k.pose()[0][:2] - p0[:2]))
    finally:
        c.disconnect()


SIZES = {
    "step": [0.03, 0.05, 0.08, 0.10, 0.12, 0.15, 0.20],
    "wall": [0.03, 0.05, 0.08, 0.10, 0.12, 0.15, 0.20, 0.40],
    "slope": [5, 10, 15, 20, 25, 30, 40],
    "gap": [0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.40],
}
UNITS = {"step": "m", "wall": "m", "slope": "deg", "gap": "m"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gait", default="normal")
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--skip-climb", action="store_true")
    a = ap.parse_args(argv)
    if not a.skip_climb:
        print(f"gait {a.gait}: climbing (S = crossed, F = fell, . = failed)")
        for kind, sizes in SIZES.items():
            runs = [run_scenario(kind, s, a.gait) for s in sizes]
            marks = " ".join(
                f"{s:g}:{'S' if r.success else ('F' if r.fell else '.')}"
                for s, r in zip(sizes, runs, strict=True)
            )
            best = max((r.size for r in runs if r.success), default=0.0)
            print(f"  {kind:5s} [{UNITS[kind]}] {marks}   largest crossed: {best:g}", flush=True)
    for bumps in (0.0, 0.04):
        w = time.perf_counter()
        res = [fall_episode(s, a.gait, bumps) for s in range(a.episodes)]
        falls = sum(f for f, _ in res)
        dist = np.array([d for _, d in res])
        where = "flat ground" if bumps == 0 else f"{bumps * 100:g} cm random bumps"
        print(
            f"falls: {falls}/{a.episodes} episodes of 10 s on {where} "
            f"(distance {dist.mean():.2f} +- {dist.std():.2f} m, "
            f"{time.perf_counter() - w:.0f} s wall)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
