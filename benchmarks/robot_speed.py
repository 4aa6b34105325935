"""Real-time factor of Krock's simulation (simulated seconds per wall second), one process.

    python benchmarks/robot_speed.py [--seconds 20] [--gait normal]

Two grounds: a flat plane and a 10x10 m heightfield at 2 cm/px (501x501 samples) with
gentle random relief of a few centimetres. Both at the physics settings of
`krocktrav.robot.configure_physics`; the robot walks through `Krock.step(1/50)` as the
simulation stage calls it, and the pose is read every step, as the logger does.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from krocktrav.sim.robot import PHYSICS_DT, Krock, configure_physics
from krocktrav.world.heightfield import add_heightfield
from krocktrav.world.heightmap import Heightmap


def relief(seed: int = 0, n: int = 501, res: float = 0.02, amp: float = 0.03) -> Heightmap:
    """Smooth random relief: uniform noise on a 20 cm grid, bilinearly upsampled."""
    rng = np.random.default_rng(seed)
    step = 10
    coarse = rng.uniform(0, amp, (n // step + 2, n // step + 2))
    u = np.arange(n) / step
    i0 = np.floor(u).astype(int)
    f = u - i0
    rows = coarse[i0] * (1 - f)[:, None] + coarse[i0 + 1] * f[:, None]
    h = rows[:, i0] * (1 - f)[None, :] + rows[:, i0 + 1] * f[None, :]
    half = (n - 1) * res / 2
    return Heightmap(h.astype(np.float32), res, (-half, -half))


def measure(ground: str, seconds: float, gait: str) -> dict:
    c = BulletClient(pybullet.DIRECT)
    try:
        settings = configure_physics(c)
        if ground == "flat":
            c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
            z0 = 0.0
        else:
            hm = relief()
            add_heightfield(c, hm)
            z0 = float(hm.height_at(0.0, 0.0))
        k = Krock(c, gait=gait)
        k.reset(0.0, 0.0, 0.0, z0 + k.standing_height_m + 0.05)
        k.hold(1.0)
        k.step(1.0)  # past the gait's ramp-in
        n = int(round(seconds * 50))
        w = time.perf_counter()
        for _ in range(n):
            k.step(0.02)
            k.pose()
        wall = time.perf_counter() - w
        return {
            "ground": ground,
            "rtf": seconds / wall,
            "physics_steps_per_s": seconds / PHYSICS_DT / wall,
            "settings": settings,
        }
    finally:
        c.disconnect()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--gait", default="normal")
    a = ap.parse_args(argv)
    for ground in ("flat", "heightfield"):
        r = measure(ground, a.seconds, a.gait)
        s = r["settings"]
        print(
            f"{ground:12s} real-time factor {r['rtf']:5.1f}x  "
            f"({r['physics_steps_per_s']:.0f} physics steps/s; dt {s['timestep_s']:.4f} s, "
            f"{s['num_solver_iterations']} solver iterations, "
            f"control every {s['control_period_s']:.3f} s)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
