"""The `probe` terrain family: a grid of lanes, one hand-made obstacle each (a wall, a
step up or down, a ramp or a trench of a magnitude that grows across the columns), for
the simulator-vs-network test on cells of known difficulty (use.probe)."""

from __future__ import annotations

from typing import Any

import numpy as np

from krocktrav.errors import SpecError
from krocktrav.world.context import SpecContext

PROBE_OBSTACLES = ("wall", "step_up", "step_down", "ramp", "trench")
# What `magnitude` means for each obstacle, and its unit.
PROBE_MAGNITUDE = {
    "wall": ("height", "m"),
    "step_up": ("height", "m"),
    "step_down": ("height", "m"),
    "ramp": ("slope", "deg"),
    "trench": ("width", "m"),
}
# Room a lane needs ahead of its obstacle: the robot walks about 1 m in a probe episode.
_PROBE_CLEAR_M = 0.3


def _spread(v: Any, n: int) -> np.ndarray:
    """A number repeated, or [lo, hi] spread evenly over n values (lo alone when n = 1)."""
    lo, hi = (v, v) if not isinstance(v, list) else v
    return np.linspace(lo, hi, n) if n > 1 else np.array([float(lo)])


def probe_layout(ctx: SpecContext) -> dict[str, Any]:
    """The cells of a probe map: a grid of lanes, one obstacle each, walked along +x.

    Column c holds magnitude value c, row r distance value r. In its lane the robot is
    spawned `lead_m` behind the cell's start pose, so that it reaches the start pose about
    when its gait is steady and its labelled window begins; the obstacle's near edge is
    `distance_m` ahead of the start pose. Returned as the sidecar's `cells` (start and spawn
    poses, the simulator's spawn strategy 'cells') and `probe` (the grid's axes) records.
    """
    p, res = ctx.params, ctx.res
    ny, nx = ctx.shape
    size_x, size_y = (nx - 1) * res, (ny - 1) * res
    cols, rows = p["columns"], p["rows"]
    mags, dists = _spread(p["magnitude"], cols), _spread(p["distance_m"], rows)
    kind = p["obstacle"]
    extent = {"wall": p["thickness_m"], "trench": float(mags.max())}.get(kind, 0.0)
    pitch_x = (size_x - 2 * p["margin_m"]) / cols
    pitch_y = (size_y - 2 * p["margin_m"]) / rows
    need_x = p["behind_m"] + float(dists.max()) + extent + _PROBE_CLEAR_M
    need_x = max(need_x, p["behind_m"] + 1.0)
    if pitch_x < need_x - 1e-9 or pitch_y < 1.0 - 1e-9:
        raise SpecError.at(
            ctx.spec_path,
            "size_m",
            f"{size_x:g} x {size_y:g} m holds lanes of {pitch_x:.2f} x {pitch_y:.2f} m; a lane "
            f"needs at least {need_x:.2f} m along x (behind_m + distance + obstacle + "
            f"{_PROBE_CLEAR_M} m) and 1 m along y: size_m must be at least "
            f"[{2 * p['margin_m'] + cols * need_x:.2f}, {2 * p['margin_m'] + rows:.2f}]",
        )
    if p["lead_m"] > p["behind_m"]:
        raise SpecError.at(ctx.spec_path, "params.lead_m", "must be at most params.behind_m")
    cells = []
    for r, d in enumerate(dists):
        for c, m in enumerate(mags):
            x0 = p["margin_m"] + c * pitch_x + p["behind_m"]
            y0 = p["margin_m"] + (r + 0.5) * pitch_y
            cells.append(
                {
                    "cell": len(cells),
                    "row": r,
                    "col": c,
                    "magnitude": round(float(m), 6),
                    "distance_m": round(float(d), 6),
                    "x": round(x0, 6),
                    "y": round(y0, 6),
                    "yaw": 0.0,
                    "spawn_x": round(x0 - p["lead_m"], 6),
                    "spawn_y": round(y0, 6),
                    # The lane: [x_min, x_max] x [y_min, y_max] in metres.
                    "lane_m": [
                        round(x0 - p["behind_m"], 6),
                        round(x0 - p["behind_m"] + pitch_x, 6),
                        round(y0 - pitch_y / 2, 6),
                        round(y0 + pitch_y / 2, 6),
                    ],
                }
            )
    name, unit = PROBE_MAGNITUDE[kind]
    return {
        "probe": {
            "obstacle": kind,
            "magnitude": name,
            "unit": unit,
            "columns": [round(float(m), 6) for m in mags],
            "rows": [round(float(d), 6) for d in dists],
            "lead_m": p["lead_m"],
        },
        "cells": cells,
    }


def _probe(ctx: SpecContext) -> np.ndarray:
    """The `probe` family's heights: each cell's obstacle in its lane, flat elsewhere."""
    p, res = ctx.params, ctx.res
    layout = probe_layout(ctx)
    ctx.meta = layout  # for the map's sidecar
    ny, nx = ctx.shape
    x = np.arange(nx, dtype=np.float64) * res
    y = np.arange(ny, dtype=np.float64) * res
    h = np.zeros(ctx.shape, np.float32)
    kind = p["obstacle"]
    for cell in layout["cells"]:  # a few dozen cells, each one slice of the grid
        x_lo, x_hi, y_lo, y_hi = cell["lane_m"]
        rows = slice(*np.searchsorted(y, [y_lo, y_hi]))
        m, edge = cell["magnitude"], cell["x"] + cell["distance_m"]
        far = {"wall": edge + p["thickness_m"], "trench": edge + m}.get(kind, x_hi)
        cols = slice(*np.searchsorted(x, [edge - 1e-9, far - 1e-9]))
        if kind in ("wall", "step_up"):
            h[rows, cols] = m
        elif kind == "step_down":
            h[rows, cols] = -m
        elif kind == "trench":
            h[rows, cols] = -p["depth_m"]
        else:  # ramp: up at the slope for ramp_length_m, then a plateau to the lane's end
            run = np.clip(x[cols] - edge, 0.0, p["ramp_length_m"])
            h[rows, cols] = (run * np.tan(np.radians(m)))[None, :]
    return h
