"""Procedural terrain families: seeded noise functions that give heights in metres.

Most families follow the noise-function construction of the wheeled-robot study: a scalar
function of smooth 2-D noise (k*n for hills, a quantiser for steps, the zero level set for
bars, rails and walls), with one parameter ramping along x and another along y so each
map holds easy and hard ground. A parameter marked with an axis takes either a number or
``[lo, hi]``, ramped linearly from the map's low edge to its high edge on that axis.
Each family declares its parameters (`Param`); `krocktrav.world.spec` turns those
declarations into the JSON schema that checks a spec.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from krocktrav.world.context import SpecContext
from krocktrav.world.probe_cells import PROBE_OBSTACLES, _probe


@dataclass(frozen=True)
class Param:
    """One family parameter: its default (REQUIRED if none), kind, ramp axis and meaning."""

    default: Any
    kind: str  # number | positive | nonneg | fraction | int | bool | choice | str | base | res
    doc: str
    axis: str | None = None  # "x" or "y": may be given as [lo, hi] and ramps along that axis
    choices: tuple[str, ...] = ()


REQUIRED = object()


@dataclass(frozen=True)
class Family:
    func: Callable[[SpecContext], np.ndarray]
    params: dict[str, Param]
    doc: str


# The old private name of SpecContext.
_Ctx = SpecContext


def _noise(rng: np.random.Generator, shape: tuple[int, int], period_px: float) -> np.ndarray:
    """Smooth value noise in [-1, 1] (max |n| = 1) with features of about `period_px` px.

    A random lattice with spacing `period_px`, evaluated bicubically at the map's samples
    only (so a 33 m period costs no more than a 10 cm one), at a random sub-cell offset so
    lattice lines do not line up with the map's edges.
    """
    ny, nx = shape
    period_px = max(float(period_px), 1.5)
    gy, gx = int(np.ceil(ny / period_px)) + 4, int(np.ceil(nx / period_px)) + 4
    coarse = rng.uniform(-1.0, 1.0, size=(gy, gx)).astype(np.float32)
    oy, ox = rng.uniform(0.0, 1.0, size=2)
    mx = (1.0 + ox + np.arange(nx, dtype=np.float64) / period_px).astype(np.float32)
    my = (1.0 + oy + np.arange(ny, dtype=np.float64) / period_px).astype(np.float32)
    n = cv2.remap(
        coarse,
        np.broadcast_to(mx[None, :], shape).copy(),
        np.broadcast_to(my[:, None], shape).copy(),
        cv2.INTER_CUBIC,
        borderMode=cv2.BORDER_REFLECT,
    )
    return n / max(float(np.abs(n).max()), 1e-6)


def _noise_ramped(
    ctx: SpecContext, purpose: str, period: Any, axis: str, octaves: int = 1
) -> np.ndarray:
    """Noise whose feature size is `period` metres, or ramps from lo to hi along `axis`.

    A ramped period is a blend of the two end scales, renormalised so the amplitude stays
    even across the blend.
    """
    lo, hi = (period, period) if not isinstance(period, list) else period

    def fractal(p_m: float, tag: str) -> np.ndarray:
        rng = ctx.rng(f"{purpose}/{tag}")
        total = np.zeros(ctx.shape, np.float32)
        for o in range(octaves):  # a handful of octaves, each a whole-array operation
            total += 0.5**o * _noise(rng, ctx.shape, p_m / ctx.res / 2**o)
        return total

    if lo == hi:
        n = fractal(lo, "lo")
    else:
        t = ctx.t(axis)
        n = ((1 - t) * fractal(lo, "lo") + t * fractal(hi, "hi")) / np.sqrt((1 - t) ** 2 + t**2)
    return n / max(float(np.abs(n).max()), 1e-6)


def _zero_line_distance(n: np.ndarray) -> np.ndarray:
    """Distance in px from each pixel to the zero level set of `n`."""
    s = n > 0
    line = np.zeros(n.shape, bool)
    line[:, :-1] |= s[:, :-1] != s[:, 1:]
    line[:-1, :] |= s[:-1, :] != s[1:, :]
    return cv2.distanceTransform((~line).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def _band(ctx: SpecContext, dist_px: np.ndarray, width_m: Any) -> np.ndarray:
    """Pixels within a band of `width_m` (number or ramp) centred on the zero lines."""
    half_px = (np.asarray(width_m, np.float32) / ctx.res - 1.0) / 2.0
    return dist_px <= half_px


def _quantile_threshold(n: np.ndarray, frac_above: Any) -> np.ndarray | float:
    """Threshold(s) on `n` that leave the fraction `frac_above` of the map above them."""
    s = np.sort(n, axis=None)
    q = np.clip(1.0 - np.asarray(frac_above, np.float64), 0.0, 1.0)
    idx = np.minimum((q * s.size).astype(np.int64), s.size - 1)
    thr = s[idx]
    # A fraction of exactly zero must leave nothing above.
    thr = np.where(q >= 1.0, np.inf, thr)
    return thr.astype(np.float32) if thr.ndim else float(thr)


def _rocks(
    ctx: SpecContext, height_name: str, feature_name: str, purpose: str = "rocks"
) -> np.ndarray:
    """Rock texture: the positive part of two-octave noise, `height` tall at the peaks."""
    n = _noise_ramped(ctx, purpose, ctx.params[feature_name], ctx.axes[feature_name], 2)
    return np.maximum(n, 0.0) * ctx.ramp(height_name)


# --------------------------------------------------------------------------- families


def _flat(ctx: SpecContext) -> np.ndarray:
    return np.full(ctx.shape, ctx.params["height_m"], np.float32)


def _bumps(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "bumps", p["period_m"], "y", p["octaves"])
    if p["positive"]:  # k*max(n, 0): bumps on flat ground
        n = np.maximum(n, 0.0)
    return n * ctx.ramp("height_m", "x")


def _holes(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "holes", p["period_m"], "y")
    thr = _quantile_threshold(n, ctx.ramp("fill", "y"))
    return -(n > thr).astype(np.float32) * ctx.ramp("depth_m", "x")


def _steps(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "steps", p["period_m"], "y")
    # Terrace edges at equal-area quantiles; levels = 1 is k*sign(n), one step on n = 0.
    thr = _quantile_threshold(n, np.arange(p["levels"], 0, -1) / (p["levels"] + 1))
    level = np.searchsorted(np.atleast_1d(thr), n, side="left").astype(np.float32)
    return level * ctx.ramp("step_m", "x")


def _rails(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "rails", p["spacing_m"], "y"))
    return -_band(ctx, d, ctx.ramp("width_m", "y")).astype(np.float32) * ctx.ramp("depth_m", "x")


def _bars(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "bars", p["spacing_m"], "y"))
    return _band(ctx, d, ctx.ramp("width_m", "y")).astype(np.float32) * ctx.ramp("height_m", "x")


def _walls(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "walls", p["spacing_m"], "y"))
    wall = _band(ctx, d, p["thickness_m"])
    # Openings: where a second noise is high, the wall is cut; the open fraction ramps in y.
    g = _noise_ramped(ctx, "gaps", p["gap_period_m"], "y")
    wall &= g <= _quantile_threshold(g, ctx.ramp("gap_fraction", "y"))
    return wall.astype(np.float32) * ctx.ramp("height_m", "x")


def _slope(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    hills = _noise_ramped(ctx, "slope", p["period_m"], "y") * ctx.ramp("height_m", "x")
    return hills + _rocks(ctx, "rocks_m", "rock_feature_m")


def _ramps(ctx: SpecContext) -> np.ndarray:
    p = ctx.params
    ny, nx = ctx.shape
    a = np.radians(p["direction_deg"])
    x = np.arange(nx, dtype=np.float32)[None, :] * ctx.res
    y = np.arange(ny, dtype=np.float32)[:, None] * ctx.res
    u = x * np.cos(a) + y * np.sin(a)
    period = p["period_m"]
    tri = period / 2 - np.abs(np.mod(u, period) - period / 2)  # distance to the valley line
    slope = np.tan(np.radians(ctx.ramp("angle_deg", "y")))
    h = np.minimum(slope * np.maximum(tri - p["plateau_m"] / 2, 0.0), p["rise_m"])
    return h + _rocks(ctx, "rocks_m", "rock_feature_m")


def _rock_texture(ctx: SpecContext) -> np.ndarray:
    base = ctx.extra.get("base")
    r = _rocks(ctx, "height_m", "feature_m")
    return r if base is None else base + r


def _import(ctx: SpecContext) -> np.ndarray:
    from krocktrav.world.dem import import_heights

    return import_heights(ctx)


_RAMP_X = "ramps along x when given as [lo, hi]"
_RAMP_Y = "ramps along y when given as [lo, hi]"

FAMILIES: dict[str, Family] = {
    "flat": Family(
        _flat,
        {
            "height_m": Param(0.0, "number", "constant height (m)"),
        },
        "Flat ground (the calibration map).",
    ),
    "bumps": Family(
        _bumps,
        {
            "height_m": Param(
                [0.02, 0.2], "nonneg", f"peak height of the noise (m); {_RAMP_X}", "x"
            ),
            "period_m": Param([0.5, 1.0], "positive", f"feature size (m); {_RAMP_Y}", "y"),
            "octaves": Param(1, "int", "noise octaves (each half the size and amplitude)"),
            "positive": Param(False, "bool", "keep only the positive part: bumps on flat ground"),
        },
        "Smooth hills k*n at one scale (or a blend of two scales along y).",
    ),
    "holes": Family(
        _holes,
        {
            "depth_m": Param([0.05, 0.3], "nonneg", f"hole depth (m); {_RAMP_X}", "x"),
            "fill": Param(
                [0.05, 0.35], "fraction", f"fraction of ground that is hole; {_RAMP_Y}", "y"
            ),
            "period_m": Param(0.6, "positive", "hole size scale (m)", "y"),
        },
        "Flat ground with steep-walled holes.",
    ),
    "steps": Family(
        _steps,
        {
            "step_m": Param([0.02, 0.2], "nonneg", f"height of each step (m); {_RAMP_X}", "x"),
            "period_m": Param([1.0, 3.0], "positive", f"terrace size (m); {_RAMP_Y}", "y"),
            "levels": Param(4, "int", "number of step edges (1 = one step along n = 0)"),
        },
        "Terraces: the noise quantised into equal-area levels.",
    ),
    "rails": Family(
        _rails,
        {
            "depth_m": Param([0.02, 0.15], "nonneg", f"groove depth (m); {_RAMP_X}", "x"),
            "width_m": Param([0.02, 0.2], "positive", f"groove width (m); {_RAMP_Y}", "y"),
            "spacing_m": Param(1.0, "positive", "noise period setting the groove spacing (m)", "y"),
        },
        "Narrow grooves along the zero lines of the noise.",
    ),
    "bars": Family(
        _bars,
        {
            "height_m": Param([0.03, 0.30], "nonneg", f"bar height (m); {_RAMP_X}", "x"),
            "width_m": Param([0.02, 0.30], "positive", f"bar width (m); {_RAMP_Y}", "y"),
            "spacing_m": Param(1.0, "positive", "noise period setting the bar spacing (m)", "y"),
        },
        "Raised bars (low walls) along the zero lines, from a distance transform.",
    ),
    "walls": Family(
        _walls,
        {
            "height_m": Param([0.2, 0.6], "nonneg", f"wall height (m); {_RAMP_X}", "x"),
            "thickness_m": Param(0.1, "positive", "wall thickness (m)"),
            "spacing_m": Param(2.0, "positive", "noise period setting the wall spacing (m)", "y"),
            "gap_fraction": Param(
                [0.6, 0.1], "fraction", f"fraction of wall length left open; {_RAMP_Y}", "y"
            ),
            "gap_period_m": Param(1.0, "positive", "size of the openings (m)", "y"),
        },
        "Tall walls with openings, along the zero lines of a coarse noise.",
    ),
    "slope": Family(
        _slope,
        {
            "height_m": Param([0.2, 1.0], "nonneg", f"hill amplitude (m); {_RAMP_X}", "x"),
            "period_m": Param(5.0, "positive", f"hill size (m); {_RAMP_Y}", "y"),
            "rocks_m": Param([0.0, 0.05], "nonneg", f"rock height (m); {_RAMP_Y}", "y"),
            "rock_feature_m": Param(0.1, "positive", "rock size (m)", "y"),
        },
        "Long slopes (large smooth hills) with rocks.",
    ),
    "ramps": Family(
        _ramps,
        {
            "angle_deg": Param([5.0, 30.0], "nonneg", f"ramp angle (deg); {_RAMP_Y}", "y"),
            "rise_m": Param(0.4, "nonneg", "height of the plateaus above the valleys (m)"),
            "period_m": Param(4.0, "positive", "distance between valley lines (m)"),
            "plateau_m": Param(0.5, "nonneg", "width of the valley floor (m)"),
            "direction_deg": Param(0.0, "number", "direction the ramps climb, from +x (deg)"),
            "rocks_m": Param([0.0, 0.04], "nonneg", f"rock height (m); {_RAMP_X}", "x"),
            "rock_feature_m": Param(0.1, "positive", "rock size (m)", "x"),
        },
        "Ramps up to plateaus and back down, with rocks.",
    ),
    "rocks": Family(
        _rock_texture,
        {
            "height_m": Param([0.0, 0.08], "nonneg", f"rock height (m); {_RAMP_X}", "x"),
            "feature_m": Param(0.1, "positive", f"rock size (m); {_RAMP_Y}", "y"),
            "base": Param(
                None,
                "base",
                "map the rocks are laid over: a spec path relative to "
                "this file, or an inline {family, params[, seed]}",
            ),
        },
        "Rock texture, alone or laid over another map.",
    ),
    "probe": Family(
        _probe,
        {
            "obstacle": Param(
                REQUIRED,
                "choice",
                "what every cell tests: wall, step_up, step_down, ramp or trench",
                choices=PROBE_OBSTACLES,
            ),
            "magnitude": Param(
                REQUIRED,
                "nonneg",
                "wall or step height (m), ramp slope (deg) or trench width (m); [lo, hi] is "
                "spread evenly over the columns (along x)",
                "x",
            ),
            "columns": Param(8, "int", "cells along x (magnitude values)"),
            "distance_m": Param(
                0.2,
                "nonneg",
                "from the cell's start pose to the obstacle's near edge (m); [lo, hi] is "
                "spread evenly over the rows (along y)",
                "y",
            ),
            "rows": Param(1, "int", "cells along y (distance values)"),
            "thickness_m": Param(0.1, "positive", "wall thickness (m)"),
            "depth_m": Param(0.3, "positive", "trench depth (m)"),
            "ramp_length_m": Param(1.0, "positive", "ramp length before its plateau (m)"),
            "behind_m": Param(
                0.8, "positive", "lane length behind the start pose (robot, spawn and patch) (m)"
            ),
            "lead_m": Param(
                0.2,
                "nonneg",
                "spawn this far behind the start pose: Krock's flat-ground walk from the "
                "spawn to its steady gait (m)",
            ),
            "margin_m": Param(0.6, "nonneg", "flat border around the grid (m)"),
        },
        "Hand-made test terrain: a grid of lanes, each one obstacle at a known distance "
        "ahead of a known start pose (the simulator's 'cells' spawn).",
    ),
    "import": Family(
        _import,
        {
            "file": Param(
                REQUIRED,
                "str",
                "heightmap file relative to this spec (.png 8/16-bit, "
                ".npy, .npz, .tif/.tiff), or matplotlib:<sample data>",
            ),
            "key": Param(
                "", "str", "array name inside a .npz (default: 'elevation' or the only one)"
            ),
            "height_scale_m": Param(
                None, "positive", "PNG only: metres at the full-scale value (255 or 65535)"
            ),
            "file_resolution_m": Param(
                None,
                "res",
                "pixel size of the file in metres, number or "
                "[dx, dy]; required unless the file says it",
            ),
            "horizontal_scale": Param(1.0, "positive", "factor from file metres to robot metres"),
            "vertical_scale": Param(1.0, "positive", "factor applied to the heights"),
            "subtract_min": Param(False, "bool", "shift heights so the lowest is 0"),
            "offset_m": Param(0.0, "number", "added to the heights after scaling (m)"),
            "nodata": Param(
                None,
                "number",
                "file value marking cells without data (PNG: the pixel value; others: "
                "the stored value); NaN and a GeoTIFF's nodata tag are no-data too",
            ),
            "row0": Param(
                "auto",
                "choice",
                "edge that row 0 of the file holds: north (images, "
                "GeoTIFF, .npz) or south (.npy, our own convention)",
                choices=("auto", "north", "south"),
            ),
        },
        "A user heightmap or DEM, resampled to resolution_m.",
    ),
}
