"""An animated GIF of one planned walk: the trial re-run (deterministic) while a second
PyBullet client mirrors the robot for TinyRenderer (sim.render); a closed-loop method
replans as in its trial."""

from __future__ import annotations

import logging
import math

import numpy as np

from krocktrav.files import read_json
from krocktrav.nav import planner as planning
from krocktrav.nav.methods import METHODS, maps_kind
from krocktrav.sim.render import GIF_SPEEDUP, HEIGHT, WIDTH, snapshot, terrain_view
from krocktrav.sim.robot import Krock, configure_physics, resolve_urdf

log = logging.getLogger(__name__)


def render_trial(
    cfg: dict,
    heightmap: str,
    plans_path: str,
    pair: int,
    out_gif: str,
    maps_npy: str | None = None,
    maps_info: str | None = None,
    tuning_path: str | None = None,
) -> None:
    """Re-run one trial of a plan file (the same simulation as its trial: deterministic)
    and draw it into an animated GIF: the robot followed by the camera, the planned path
    as a line of dots; a closed-loop method (given its maps) replans as in its trial.
    Rendering happens in a second client that only mirrors the robot,
    so the physics are those of the trial."""
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    from krocktrav.files import atomic_path
    from krocktrav.nav import walk
    from krocktrav.use import oriented_maps
    from krocktrav.world.heightfield import add_heightfield_tiles
    from krocktrav.world.heightmap import Heightmap

    plans = walk.load_plans(plans_path)
    # The pair asked for if it has a path, else the first that has one.
    with_path = [p for p in plans["pairs"] if p["status"] == "path"]
    chosen = [p for p in with_path if p["pair"] == pair] + with_path
    if not chosen:
        from PIL import Image, ImageDraw

        img = Image.new("RGB", (WIDTH, HEIGHT), "white")
        ImageDraw.Draw(img).text(
            (20, HEIGHT // 2), f"{plans['map']} {plans['method']}: no planned path", fill="black"
        )
        with atomic_path(out_gif) as tmp:
            img.save(tmp, format="GIF")
        log.warning("%s: no pair has a path; wrote a placeholder GIF", plans_path)
        return
    hm = Heightmap.load(heightmap)
    pr = chosen[0]
    replan = None
    if METHODS.get(plans["method"], (None, False))[1] and maps_npy and maps_info:
        tuning = read_json(tuning_path) if tuning_path else None
        maps = oriented_maps.load(maps_npy, maps_info)
        maps = planning.inside_walk(maps, hm, cfg["simulation"]["edge_margin_m"])
        planner = planning.planner_for(cfg, maps_kind(plans["method"]), maps, tuning)
        replan = walk.replanner(planner, pr, [])
    path = np.array(pr["waypoints"])[:, :2]
    phys = BulletClient(pybullet.DIRECT)
    view = BulletClient(pybullet.DIRECT)
    try:
        configure_physics(phys)
        add_heightfield_tiles(phys, hm)
        k = Krock(phys, cfg["robot"]["urdf"], cfg["robot"]["gait"])
        lo, hi = path.min(axis=0) - 1.5, path.max(axis=0) + 1.5
        terrain_view(view, hm, (lo[0], hi[0], lo[1], hi[1]))
        dots = path[:: max(1, len(path) // 60)]
        z = hm.height_at(dots[:, 0], dots[:, 1]) + 0.02
        vis = view.createVisualShape(view.GEOM_SPHERE, radius=0.025, rgbaColor=[0.1, 0.3, 0.9, 1])
        view.createMultiBody(0, -1, vis, batchPositions=np.c_[dots, z].tolist())
        mirror = view.loadURDF(str(resolve_urdf(cfg["robot"]["urdf"])), [0, 0, 1])
        proj = view.computeProjectionMatrixFOV(
            fov=50, aspect=WIDTH / HEIGHT, nearVal=0.05, farVal=30
        )
        goal = pr["goal"]
        cam_yaw = math.degrees(math.atan2(goal[1] - path[0, 1], goal[0] - path[0, 0])) - 90
        every = max(1, int(round(cfg["simulation"]["pose_rate_hz"] / cfg["plan"]["gif_fps"])))
        frames = []
        count = [0]

        def frame(robot, t: float) -> None:
            count[0] += 1
            if (count[0] - 1) % every:
                return
            pos, orn = phys.getBasePositionAndOrientation(robot.body)
            view.resetBasePositionAndOrientation(mirror, pos, orn)
            for j, q in zip(robot.joint_ids, robot.joint_lists()[0], strict=True):
                view.resetJointState(mirror, j, q)
            target = [pos[0], pos[1], pos[2] - 0.1]
            frames.append(snapshot(view, target, cam_yaw, -35, 2.6, proj, shadow=0))

        res = walk.walk(k, None, hm, path, goal, cfg, on_pose=frame, replan=replan)
    finally:
        phys.disconnect()
        view.disconnect()
    ms = int(round(1000 * every / cfg["simulation"]["pose_rate_hz"] / GIF_SPEEDUP))
    with atomic_path(out_gif) as tmp:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:], duration=ms, loop=0
        )
    log.info(
        "GIF of %s %s pair %d: %s, %d frames",
        plans["map"],
        plans["method"],
        pair,
        res["outcome"],
        len(frames),
    )
