"""What Krock's body covers: its extents measured from the URDF at the zero pose
(`body_geometry`), and the ground its whole body sweeps while walking (`gait_footprint`,
measured by driving the model on a plane). The patch geometry and the spawn checks are
built from these."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from krocktrav.sim.robot import (
    BODY_LINKS,
    CONTROL_EVERY,
    DEFAULT_URDF,
    PHYSICS_DT,
    STRIDE_HZ,
    Krock,
    _resolve,
    configure_physics,
)


def body_geometry(urdf_path: str | Path = DEFAULT_URDF) -> dict:
    """Body extents measured by loading the URDF at its zero pose (spine straight).

    length_m: head tip to the hind end of the hind girdle; head_offset_m: head tip ahead
    of the pose reference point (the front girdle's frame origin).
    """
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    c = BulletClient(pybullet.DIRECT)
    try:
        body = c.loadURDF(_resolve(urdf_path), [0, 0, 1], flags=c.URDF_USE_INERTIA_FROM_FILE)
        names = {c.getJointInfo(body, j)[12].decode(): j for j in range(c.getNumJoints(body))}
        names[c.getBodyInfo(body)[0].decode()] = -1
        boxes = {n: c.getAABB(body, names[n]) for n in BODY_LINKS}
        # Legs included: what stands on the ground at a spawn (the flat-spawn check).
        legs = [c.getAABB(body, j) for j in range(-1, c.getNumJoints(body))]
        stance = max(max(abs(b[0][1]), abs(b[1][1])) for b in legs)
        lo = np.min([b[0] for b in boxes.values()], axis=0)
        hi = np.max([b[1] for b in boxes.values()], axis=0)
        mass = sum(c.getDynamicsInfo(body, j)[0] for j in range(-1, c.getNumJoints(body)))
        # The pose reference: the base link's frame origin (its COM is offset from it).
        com = c.getBasePositionAndOrientation(body)[0][0]
        ref_x = com - c.getDynamicsInfo(body, -1)[3][0]
        return {
            "length_m": float(hi[0] - lo[0]),
            "head_offset_m": float(hi[0] - ref_x),
            "tail_offset_m": float(ref_x - lo[0]),
            "body_width_m": float(hi[1] - lo[1]),
            "stance_half_width_m": float(stance),
            "body_thickness_m": float(hi[2] - lo[2]),
            "mass_kg": float(mass),
            "num_joints": int(
                sum(
                    c.getJointInfo(body, j)[2] != c.JOINT_FIXED for j in range(c.getNumJoints(body))
                )
            ),
        }
    finally:
        c.disconnect()


def gait_footprint(
    urdf_path: str | Path = DEFAULT_URDF,
    gait: str = "normal",
    strides: float = 2.0,
    settle_s: float = 1.0,
    warmup_strides: float = 2.0,
) -> dict:
    """Ground the whole body covers while walking, measured by driving the model on a plane.

    Every link's collision shapes (getAABB, margin included: girdles, head, trunk, each leg
    segment and foot) are sampled at the control rate over `strides` full strides of steady
    walking (after a settle and `warmup_strides`, which include the one-stride ramp-in). The
    extents are in the pose frame: origin at the pose reference (front girdle origin), x
    along the commanded heading (yaw 0, which the heading controller holds; on flat ground
    the stride-averaged body axis stays within a fraction of a degree of it).
    """
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    c = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(c)
        c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        k = Krock(c, urdf_path, gait)
        k.reset(0.0, 0.0, 0.0, k.standing_height_m + 0.02)
        k.hold(settle_s)
        dt = PHYSICS_DT * CONTROL_EVERY
        k.step(round(warmup_strides / STRIDE_HZ / dt) * dt)
        links = [c.getBodyInfo(k.body)[0].decode()] + [
            c.getJointInfo(k.body, j)[12].decode() for j in range(c.getNumJoints(k.body))
        ]
        n = int(math.ceil(strides / STRIDE_HZ / dt))
        rel = np.empty((n, len(links), 2, 2))  # sample, link, (lo, hi), (x, y)
        yaws = np.empty(n)
        for i in range(n):
            k.step(dt)
            pos, orn = k.pose()
            yaws[i] = c.getEulerFromQuaternion(orn)[2]
            for j in range(len(links)):
                lo, hi = c.getAABB(k.body, j - 1)
                rel[i, j, 0] = lo[0] - pos[0], lo[1] - pos[1]
                rel[i, j, 1] = hi[0] - pos[0], hi[1] - pos[1]
    finally:
        c.disconnect()
    behind = -rel[:, :, 0, 0]  # (sample, link): how far behind the pose each link reaches
    return {
        "behind_m": float(behind.max()),
        "ahead_m": float(rel[:, :, 1, 0].max()),
        "left_m": float(rel[:, :, 1, 1].max()),
        "right_m": float(-rel[:, :, 0, 1].min()),
        "behind_p95_m": float(np.percentile(behind.max(axis=1), 95)),
        "rearmost_link": links[int(np.argmax(behind.max(axis=0)))],
        "foremost_link": links[int(np.argmax(rel[:, :, 1, 0].max(axis=0)))],
        "links": len(links),
        "samples": n,
        "measured_s": n * dt,
        "stride_hz": STRIDE_HZ,
        "stride_s": 1.0 / STRIDE_HZ,
        "gait": gait,
        # How far the body axis swings with the gait around the commanded heading.
        "body_axis_yaw_mean_deg": float(
            np.degrees(math.atan2(np.sin(yaws).mean(), np.cos(yaws).mean()))
        ),
        "body_axis_yaw_std_deg": float(np.degrees(np.std(yaws))),
    }
