"""Oriented maps measured in the simulator: the planner's upper bound (method `truth`).

On a coarse grid (`plan.truth.stride_m`, `plan.truth.headings`) Krock is dropped at each
pose, settles, walks one stride (the gait's ramp-in), then walks `advancement.window_s`;
the value is 1 if it advanced more than the labels' threshold along its heading (the
definition the network learned, data.patches.threshold_m) and did not tip over, else 0.
A pose is unknown when the body would not be on the map at the start or at the end of
the walk at the gait's top speed. The coarse values are spread to the plan's grid and
headings by nearest neighbour. Costly: one short simulation per coarse state (docs/planning.md).
"""

from __future__ import annotations

import logging
import math

import numpy as np

from krocktrav.use.oriented_maps import OrientedMaps
from krocktrav.world.heightmap import Heightmap

log = logging.getLogger(__name__)


def measure(cfg: dict, hm: Heightmap, threshold_m: float) -> OrientedMaps:
    """Coarse oriented maps of 0 / 1 (NaN unknown), one simulation per state."""
    from krocktrav.sim import robot
    from krocktrav.sim.session import dropped_walk, open_session

    sim, tc = cfg["simulation"], cfg["plan"]["truth"]
    window = cfg["advancement"]["window_s"]
    session = open_session(hm, cfg["robot"])
    client, krock = session.client, session.krock
    xmin, xmax, ymin, ymax = hm.bounds
    xs = np.arange(xmin, xmax + 1e-9, tc["stride_m"])
    ys = np.arange(ymin, ymax + 1e-9, tc["stride_m"])
    k = tc["headings"]
    probs = np.full((k, len(ys), len(xs)), np.nan, np.float32)
    # A pose is measurable when the body (0.4 m behind the pose) is on the map at the start
    # and it stays on the map for a stride and the window at the gait's top speed.
    reach = 0.45 * (1.0 / robot.STRIDE_HZ + window)
    body = 0.45
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            if hm.distance_to_edge(x, y) < body:
                continue
            for h in range(k):
                yaw = 2 * math.pi * h / k
                if hm.distance_to_edge(x + reach * math.cos(yaw), y + reach * math.sin(yaw)) < body:
                    continue
                adv, tilt = dropped_walk(krock, hm, (x, y, yaw), sim, window)
                probs[h, i, j] = float(adv > threshold_m and tilt < sim["max_tilt_rad"])
        log.info("truth: row %d/%d", i + 1, len(ys))
    client.disconnect()
    return OrientedMaps(probs, 2 * np.pi * np.arange(k) / k, xs, ys, {"method": "truth"})


def to_grid(coarse: OrientedMaps, hm: Heightmap, stride_px: int, headings: int) -> OrientedMaps:
    """Nearest-neighbour spread of coarse maps onto every stride_px-th map sample and K
    headings."""
    ny, nx = hm.shape
    xs = hm.origin[0] + np.arange(0, nx, stride_px) * hm.resolution
    ys = hm.origin[1] + np.arange(0, ny, stride_px) * hm.resolution
    d = coarse.spacing_m
    ci = np.clip(np.rint((xs - coarse.xs[0]) / d).astype(int), 0, len(coarse.xs) - 1)
    ri = np.clip(np.rint((ys - coarse.ys[0]) / d).astype(int), 0, len(coarse.ys) - 1)
    ki = coarse.heading_index(2 * np.pi * np.arange(headings) / headings)
    probs = coarse.probs[ki][:, ri][:, :, ci]
    return OrientedMaps(
        probs, 2 * np.pi * np.arange(headings) / headings, xs, ys, {"method": "truth"}
    )


def run(cfg: dict, map_name: str, heightmap: str, calibration: str, out_dir: str) -> OrientedMaps:
    """The `krocktrav truth-maps` command."""
    from krocktrav.data.calibration_file import load_calibration
    from krocktrav.data.patches import threshold_m
    from krocktrav.use import oriented_maps

    hm = Heightmap.load(heightmap)
    thr = threshold_m(cfg["patches"], load_calibration(calibration))
    coarse = measure(cfg, hm, thr)
    pc = cfg["plan"]
    maps = to_grid(coarse, hm, pc["stride_px"], pc["headings"])
    oriented_maps.save(
        maps,
        out_dir,
        map=map_name,
        method="truth",
        value="1 if Krock, dropped at the nearest coarse pose, advanced more than threshold_m",
        threshold_m=thr,
        coarse={"stride_m": coarse.spacing_m, "headings": len(coarse.headings_rad)},
        stride_px=pc["stride_px"],
    )
    return maps
