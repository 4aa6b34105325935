"""Pictures of Krock walking on flat ground: PNG frames and an animated GIF.

Uses PyBullet's TinyRenderer in DIRECT mode, so no display or GPU is needed. The camera
follows the robot from behind and to the side.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from krocktrav.sim.robot import PHYSICS_DT, Krock, configure_physics

log = logging.getLogger(__name__)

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


def snapshot(
    client, target, yaw: float, pitch: float, distance: float, proj, size=None, shadow: int = 1
):
    """One TinyRenderer picture (PIL image) of the camera looking at `target`."""
    from PIL import Image

    w, h = size or (WIDTH, HEIGHT)
    view = client.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=list(target),
        distance=distance,
        yaw=yaw,
        pitch=pitch,
        roll=0,
        upAxisIndex=2,
    )
    _, _, rgba, _, _ = client.getCameraImage(
        w, h, view, proj, renderer=client.ER_TINY_RENDERER, lightDirection=[1, 1, 2], shadow=shadow
    )
    return Image.fromarray(np.asarray(rgba, np.uint8).reshape(h, w, 4)[..., :3])


def render_walk(urdf, gait: str, seconds: float, out_dir, fps: float) -> None:
    """Walk `seconds` of simulated time and write frame_NNNN.png and walk.gif to out_dir."""
    import pybullet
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
            img = snapshot(c, [pos[0] - 0.15, pos[1], 0.1], -35, -28, 1.3, proj)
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


# Pictures of a planned walk: the terrain drawn at most this many samples a side, and the
# GIF played at this many times simulated time.
_VIEW_SAMPLES = 200
GIF_SPEEDUP = 4.0


def terrain_view(client, hm, bounds) -> None:
    """The terrain inside bounds (xmin, xmax, ymin, ymax) as a visible heightfield in a
    render-only client, subsampled to at most _VIEW_SAMPLES a side (TinyRenderer draws
    every triangle)."""
    c0, r0 = hm.to_pixel(bounds[0], bounds[2])
    c1, r1 = hm.to_pixel(bounds[1], bounds[3])
    ny, nx = hm.shape
    c0, r0 = max(int(c0), 0), max(int(r0), 0)
    c1, r1 = min(int(np.ceil(c1)), nx - 1), min(int(np.ceil(r1)), ny - 1)
    step = max(1, int(np.ceil(max(c1 - c0, r1 - r0) / _VIEW_SAMPLES)))
    h = hm.heights[r0 : r1 + 1 : step, c0 : c1 + 1 : step].astype(np.float64)
    res = hm.resolution * step
    vy, vx = h.shape
    shape = client.createCollisionShape(
        client.GEOM_HEIGHTFIELD,
        meshScale=[res, res, 1.0],
        heightfieldData=h.ravel(order="C").tolist(),
        numHeightfieldRows=vx,
        numHeightfieldColumns=vy,
    )
    x0, y0 = hm.origin[0] + c0 * hm.resolution, hm.origin[1] + r0 * hm.resolution
    body = client.createMultiBody(
        0,
        shape,
        basePosition=[x0 + (vx - 1) * res / 2, y0 + (vy - 1) * res / 2, (h.min() + h.max()) / 2],
    )
    client.changeVisualShape(body, -1, rgbaColor=[0.72, 0.66, 0.55, 1])
