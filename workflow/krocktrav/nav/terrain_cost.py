"""The planner's no-learning baseline: a traversability probability from geometry alone.

At every map sample: the slope of the surface (smoothed over `slope_window_m`) and the
step height (the height range within a `step_window_m` square), each the worst over a
disc of `footprint_m` (the body) around the pose. Each becomes 1 up to the limit Krock
crosses and falls linearly to 0 at the limit it does not (robots/krock/README.md:
slopes 10 / 15 deg, steps 5 / 8 cm); the probability is the smaller of the two. It does
not depend on the heading (the same for all K), and is unknown (NaN) where the footprint
leaves the map. Written in the traversability-map layout, so the planner reads it like
the network's maps.
"""

from __future__ import annotations

import cv2
import numpy as np

from krocktrav.use.oriented_maps import OrientedMaps
from krocktrav.world.heightmap import Heightmap


def _ramp(v: np.ndarray, easy: float, hard: float) -> np.ndarray:
    if hard <= easy:
        return (v <= easy).astype(np.float32)
    return np.clip((hard - v) / (hard - easy), 0.0, 1.0).astype(np.float32)


def _odd(n: float) -> int:
    return max(3, int(round(n)) | 1)


def slope_and_step(hm: Heightmap, tcfg: dict) -> tuple[np.ndarray, np.ndarray]:
    """Worst slope (deg) and step (m) over the footprint disc, at every map sample."""
    h = hm.heights.astype(np.float32)
    # Slope over the body's scale: over a few centimetres a small step is a steep slope.
    ks = _odd(tcfg["slope_window_m"] / hm.resolution)
    smooth = cv2.blur(h, (ks, ks), borderType=cv2.BORDER_REPLICATE)
    gy, gx = np.gradient(smooth, hm.resolution)
    slope = np.degrees(np.arctan(np.hypot(gx, gy))).astype(np.float32)
    k = _odd(tcfg["step_window_m"] / hm.resolution)
    square = np.ones((k, k), np.uint8)
    step = cv2.dilate(h, square) - cv2.erode(h, square)
    f = _odd(tcfg["footprint_m"] / hm.resolution)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (f, f))
    return cv2.dilate(slope, disc), cv2.dilate(step, disc)


def terrain_probability(hm: Heightmap, tcfg: dict) -> np.ndarray:
    """(ny, nx) float32 probability at every map sample; NaN where the footprint leaves
    the map."""
    slope, step = slope_and_step(hm, tcfg)
    p = np.minimum(_ramp(slope, *tcfg["slope_deg"]), _ramp(step, *tcfg["step_m"]))
    ny, nx = hm.shape
    x = hm.origin[0] + np.arange(nx) * hm.resolution
    y = hm.origin[1] + np.arange(ny) * hm.resolution
    edge = hm.distance_to_edge(*np.meshgrid(x, y))
    p[edge < tcfg["footprint_m"] / 2] = np.nan
    return p


def terrain_maps(hm: Heightmap, tcfg: dict, stride_px: int, headings: int) -> OrientedMaps:
    """The terrain probability on every stride_px-th sample, the same at every heading."""
    p = terrain_probability(hm, tcfg)[::stride_px, ::stride_px]
    ny, nx = p.shape
    return OrientedMaps(
        np.broadcast_to(p, (headings, ny, nx)).copy(),
        2 * np.pi * np.arange(headings) / headings,
        hm.origin[0] + np.arange(nx) * stride_px * hm.resolution,
        hm.origin[1] + np.arange(ny) * stride_px * hm.resolution,
        {"method": "terrain", "terrain": tcfg},
    )
