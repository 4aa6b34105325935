"""One PyBullet world with a map's terrain and Krock with its gait: how every simulating
job sets up (the campaign in sim.simulate, the walks of nav.walk, the dropped robot of
nav.truth_maps), so that they simulate the same physics."""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Any

from krocktrav.world.heightmap import Heightmap


def malloc_for_big_allocations() -> None:
    """Keep glibc from returning memory to the OS between PyBullet's large allocations:
    building a heightfield shape page-faults and zeroes fresh memory (0.99 -> 0.69 s)."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt(-3, 1 << 25)  # M_MMAP_THRESHOLD: 32 MiB, the largest glibc accepts
        libc.mallopt(-1, 1 << 30)  # M_TRIM_THRESHOLD
    except (OSError, AttributeError):  # not glibc: only slower
        pass


@dataclass
class Session:
    """A BulletClient with gravity, timestep and solver set, the terrain, and Krock."""

    client: Any
    krock: Any  # krocktrav.sim.robot.Krock
    physics: dict  # the settings, as run logs record them
    robot_cfg: dict

    def robot_meta(self) -> dict:
        """The robot as run logs record it: URDF, gait, body geometry, joint names."""
        from krocktrav.sim import body

        return {
            "urdf": self.robot_cfg["urdf"],
            "gait": self.robot_cfg["gait"],
            "geometry": body.body_geometry(self.robot_cfg["urdf"]),
            "joint_names": list(self.krock.joint_names),
        }

    def close(self) -> None:
        self.client.disconnect()


def open_session(hm: Heightmap, robot_cfg: dict, tiles: bool = True) -> Session:
    """The world of one job: `hm` as one heightfield, or as tiles (`tiles`, for maps of any
    size), and the robot of the config's `robot` section."""
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    from krocktrav.sim import robot
    from krocktrav.world.heightfield import add_heightfield, add_heightfield_tiles

    malloc_for_big_allocations()
    client = BulletClient(pybullet.DIRECT)
    physics = robot.configure_physics(client)
    (add_heightfield_tiles if tiles else add_heightfield)(client, hm)
    krock = robot.Krock(client, robot_cfg["urdf"], robot_cfg["gait"])
    return Session(client, krock, physics, robot_cfg)


def dropped_walk(
    krock: Any,
    hm: Heightmap,
    pose: tuple[float, float, float],
    sim_cfg: dict,
    window_s: float,
    warm_strides: float = 1.0,
) -> tuple[float, float]:
    """The dropped-robot protocol (nav.truth_maps, data.oracle): Krock dropped at `pose`
    (x, y, yaw), held for `simulation.settle_s`, walked `warm_strides` strides (the gait's
    ramp-in is the first; a fraction beyond it sets the gait's phase at the window's start),
    then `window_s`. Returns (advancement along yaw over the window in m, tilt at its end
    in rad)."""
    from krocktrav.sim import robot

    x, y, yaw = pose
    dt = robot.PHYSICS_DT * robot.CONTROL_EVERY
    z = float(hm.height_at(x, y)) + krock.standing_height_m + sim_cfg["drop_height_m"]
    krock.reset(float(x), float(y), float(yaw), z)
    krock.hold(round(sim_cfg["settle_s"] / dt) * dt)
    krock.step(round(warm_strides / robot.STRIDE_HZ / dt) * dt)
    p0, _, _ = krock.pose_floats()
    krock.step(round(window_s / dt) * dt)
    p1, _, tilt = krock.pose_floats()
    return (p1[0] - p0[0]) * math.cos(yaw) + (p1[1] - p0[1]) * math.sin(yaw), tilt
