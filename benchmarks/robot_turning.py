"""How Krock turns: yaw rate and turning radius when the heading target jumps.

The gait steers only by lengthening one side's strides (at most TURN_MAX), so it cannot
turn in place: a heading change is an arc. On flat ground the robot walks straight for
`--settle` s, then the target jumps by each angle; we measure the steady yaw rate while the
error is large (the controller saturated), the radius of the arc (speed / yaw rate), the
time to come within 5 deg of the new heading and the metres walked meanwhile. The planner's
turning edges (krocktrav.nav.lattice) must be no tighter than the radius printed here.

    python benchmarks/robot_turning.py [--gait normal] [--angles 30 60 90 180]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from krocktrav.sim.robot import DEFAULT_URDF, STRIDE_HZ, TURN_MAX, Krock, configure_physics

DT = 0.02


def measure(gait: str, angle_deg: float, settle_s: float, turn_s: float) -> dict:
    c = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(c)
        c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        k = Krock(c, DEFAULT_URDF, gait=gait)
        k.reset(0.0, 0.0, 0.0, k.standing_height_m + 0.02)
        k.hold(0.5)
        k.step(settle_s)
        sign = math.copysign(1.0, angle_deg)
        target = k.heading_target + math.radians(angle_deg)
        k.set_heading(target)
        n = int(round(turn_s / DT))
        xy = np.empty((n + 1, 2))
        yaw = np.empty(n + 1)
        for i in range(n + 1):
            if i:
                k.step(DT)
            pos, q = k.pose()
            xy[i] = pos[:2]
            yaw[i] = pybullet.getEulerFromQuaternion(q)[2]
        # The body axis sways with the gait (+-10 deg within a stride): average over one
        # stride period so the rate and the radius are those of the walked arc.
        w = int(round(1.0 / STRIDE_HZ / DT))
        kern = np.ones(w) / w
        yaw = np.convolve(np.unwrap(yaw), kern, mode="valid")
        xy = np.stack([np.convolve(xy[:, i], kern, mode="valid") for i in (0, 1)], 1)
        t = (np.arange(len(yaw)) + (w - 1) / 2) * DT
        err = sign * (target - yaw)
        reached = np.nonzero(np.abs(err) < math.radians(5))[0]
        t_reach = float(t[reached[0]]) if len(reached) else float("nan")
        # Steady turn: while the error is still over 20 deg and after the first stride
        # of the turn (the low-pass and the rate limit need it).
        sat = (err > math.radians(20)) & (t > 1.0 / STRIDE_HZ)
        rate = speed = float("nan")
        if sat.sum() > 10:
            idx = np.nonzero(sat)[0]
            i0, i1 = idx[0], idx[-1]
            rate = sign * (yaw[i1] - yaw[i0]) / (t[i1] - t[i0])
            seg = np.linalg.norm(np.diff(xy[i0 : i1 + 1], axis=0), axis=1).sum()
            speed = float(seg / (t[i1] - t[i0]))
        end = reached[0] + 1 if len(reached) else None
        dist = float(np.linalg.norm(np.diff(xy[:end], axis=0), axis=1).sum())
        over = float(math.degrees(max(0.0, (-err[reached[0] :]).max()))) if len(reached) else 0.0
        return {
            "angle_deg": angle_deg,
            "yaw_rate_deg_s": math.degrees(rate),
            "speed_m_s": speed,
            "radius_m": speed / rate if rate == rate and rate > 0 else float("nan"),
            "t_within_5deg_s": t_reach,
            "walked_m": dist,
            "overshoot_deg": over,
        }
    finally:
        c.disconnect()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--gait", default="normal")
    p.add_argument("--angles", type=float, nargs="+", default=[30, 60, 90, -90, 180])
    p.add_argument("--settle", type=float, default=2.5, help="straight walking first (s)")
    p.add_argument("--turn-s", type=float, default=20.0, help="simulated time after the jump")
    a = p.parse_args()
    print(f"gait {a.gait}, TURN_MAX {TURN_MAX} (stride change), flat ground")
    print("angle  yaw rate  speed   radius  t(<5deg)  walked  overshoot")
    t0 = time.perf_counter()
    for ang in a.angles:
        r = measure(a.gait, ang, a.settle, a.turn_s)
        print(
            f"{r['angle_deg']:5.0f}  {r['yaw_rate_deg_s']:5.1f} d/s  {r['speed_m_s']:.3f}  "
            f"{r['radius_m']:5.2f} m  {r['t_within_5deg_s']:6.2f} s  {r['walked_m']:5.2f} m  "
            f"{r['overshoot_deg']:5.1f} d"
        )
    print(f"({time.perf_counter() - t0:.1f} s wall)")


if __name__ == "__main__":
    main()
