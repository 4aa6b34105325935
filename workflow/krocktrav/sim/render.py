"""Pictures of Krock walking on flat ground: PNG frames and an animated GIF.

Uses PyBullet's TinyRenderer in DIRECT mode, so no display or GPU is needed. The camera
follows the robot from behind and to the side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from krocktrav.sim.robot import PHYSICS_DT, Krock, configure_physics

WIDTH, HEIGHT = 480, 320


def _checker(client, size: float = 6.0, tile: float = 0.5) -> None:
    """A flat plane with checker tiles (visual only) so that motion shows in the frames."""
    client.createMultiBody(0, client.createCollisionShape(client.GEOM_PLANE))
    k = int(size / tile)
    half = [tile / 2, tile / 2, 0.0005]
    for parity, grey in ((0, 0.8), (1, 0.55)):
        vis = client.createVisualShape(
            client.GEOM_BOX, halfExtents=half, rgbaColor=[grey] * 3 + [1]
        )
        pos = [
            [(i - k / 2 + 0.5) * tile, (j - k / 2 + 0.5) * tile, -0.0005]
            for i in range(k)
            for j in range(k)
            if (i + j) % 2 == parity
        ]
        client.createMultiBody(0, -1, vis, batchPositions=pos)


def render_walk(urdf, gait: str, seconds: float, out_dir, fps: float) -> None:
    """Walk `seconds` of simulated time and write frame_NNNN.png and walk.gif to out_dir."""
    import pybullet
    from PIL import Image
    from pybullet_utils.bullet_client import BulletClient

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    c = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(c)
        _checker(c, size=6.0)
        k = Krock(c, urdf, gait=gait)
        k.reset(-1.0, 0.0, 0.0, k.standing_height_m + 0.02)
        k.hold(0.5)
        frame_dt = max(PHYSICS_DT, round(1.0 / fps / PHYSICS_DT) * PHYSICS_DT)
        n = int(round(seconds / frame_dt))
        proj = c.computeProjectionMatrixFOV(fov=45, aspect=WIDTH / HEIGHT, nearVal=0.05, farVal=20)
        frames = []
        for i in range(n + 1):
            if i:
                k.step(frame_dt)
            pos, _ = k.pose()
            target = [pos[0] - 0.15, pos[1], 0.1]
            view = c.computeViewMatrixFromYawPitchRoll(
                cameraTargetPosition=target,
                distance=1.3,
                yaw=-35,
                pitch=-28,
                roll=0,
                upAxisIndex=2,
            )
            _, _, rgba, _, _ = c.getCameraImage(
                WIDTH,
                HEIGHT,
                view,
                proj,
                renderer=c.ER_TINY_RENDERER,
                lightDirection=[1, 1, 2],
                shadow=1,
            )
            img = Image.fromarray(np.asarray(rgba, np.uint8).reshape(HEIGHT, WIDTH, 4)[..., :3])
            img.save(out / f"frame_{i:04d}.png")
            frames.append(img)
        frames[0].save(
            out / "walk.gif",
            save_all=True,
            append_images=frames[1:],
            duration=int(round(1000 * frame_dt)),
            loop=0,
        )
    finally:
        c.disconnect()
