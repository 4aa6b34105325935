"""Procedural and imported terrains from the YAML specs in ``maps/``.

A spec names a generator family, its parameters, a seed, the size in metres and the
resolution in m/px (``maps/README.md`` documents every field). A spec may list several
``height_scales``; each becomes its own map named ``<stem>_x<scale>``. Heights are float32
metres, deterministic per seed.

Most families follow the noise-function construction of the wheeled-robot study: a scalar
function of smooth 2-D noise (k*n for hills, a quantiser for steps, the zero level set for
bars, rails and walls), with one parameter ramping along x and another along y so each
map holds easy and hard ground. A parameter marked with an axis takes either a number or
``[lo, hi]``, ramped linearly from the map's low edge to its high edge on that axis.
"""

from __future__ import annotations

import importlib.util
import math
import os
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from .heightmap import Heightmap

# Generation refuses maps above this many samples (about 1.6 GB of float32 scratch space).
MAX_GENERATED_SAMPLES = 50_000_000
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml keeps catalog() fast


class SpecError(ValueError):
    """A map spec is wrong; the message names the file and the field."""


@dataclass(frozen=True)
class MapEntry:
    name: str
    spec_path: Path
    height_scale: float


# --------------------------------------------------------------------------- parameters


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
    func: Callable[[_Ctx], np.ndarray]
    params: dict[str, Param]
    doc: str


def _err(spec_path: Path, fld: str, msg: str) -> SpecError:
    return SpecError(f"{spec_path}: field '{fld}': {msg}")


def _check_scalar(value: Any, kind: str, spec_path: Path, fld: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _err(spec_path, fld, f"expected a number, got {value!r}")
    if not math.isfinite(value):
        raise _err(spec_path, fld, f"must be finite, got {value!r}")
    if kind == "positive" and not value > 0:
        raise _err(spec_path, fld, f"must be > 0, got {value!r}")
    if kind == "nonneg" and not value >= 0:
        raise _err(spec_path, fld, f"must be >= 0, got {value!r}")
    if kind == "fraction" and not 0 <= value <= 1:
        raise _err(spec_path, fld, f"must be in [0, 1], got {value!r}")
    return float(value)


def _check_param(p: Param, value: Any, spec_path: Path, fld: str) -> Any:
    if p.kind in ("number", "positive", "nonneg", "fraction"):
        if isinstance(value, list):
            if p.axis is None:
                raise _err(spec_path, fld, f"takes one number, not a range ({value!r})")
            if len(value) != 2:
                raise _err(spec_path, fld, f"a ramp is [lo, hi], got {value!r}")
            return [_check_scalar(v, p.kind, spec_path, fld) for v in value]
        return _check_scalar(value, p.kind, spec_path, fld)
    if p.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise _err(spec_path, fld, f"expected an integer >= 1, got {value!r}")
        return value
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise _err(spec_path, fld, f"expected true or false, got {value!r}")
        return value
    if p.kind == "choice":
        if value not in p.choices:
            raise _err(spec_path, fld, f"is {value!r}, expected one of {list(p.choices)}")
        return value
    if p.kind == "str":
        if not isinstance(value, str) or not value:
            raise _err(spec_path, fld, f"expected a non-empty string, got {value!r}")
        return value
    if p.kind == "res":
        vals = value if isinstance(value, list) else [value, value]
        if len(vals) != 2:
            raise _err(spec_path, fld, f"expected a number or [dx, dy], got {value!r}")
        return [_check_scalar(v, "positive", spec_path, fld) for v in vals]
    if p.kind == "base":
        return value  # checked by _check_base, which needs the whole spec
    raise AssertionError(p.kind)


# --------------------------------------------------------------------------- noise helpers


@dataclass
class _Ctx:
    """What a family function sees: the grid, its validated parameters and seeded noise."""

    shape: tuple[int, int]  # (ny, nx)
    res: float
    params: dict[str, Any]
    seed: int
    spec_path: Path
    axes: dict[str, str] = field(default_factory=dict)  # ramp axis of each parameter
    extra: dict[str, Any] = field(default_factory=dict)

    def rng(self, purpose: str) -> np.random.Generator:
        # One stream per purpose: changing one component's parameters leaves the others.
        return np.random.default_rng([self.seed, zlib.crc32(purpose.encode())])

    def ramp(self, name: str, axis: str | None = None) -> np.ndarray | float:
        """The parameter as a number, or as a row/column ramping from lo to hi."""
        v = self.params[name]
        if not isinstance(v, list):
            return float(v)
        axis = axis or self.axes[name]
        ny, nx = self.shape
        if axis == "x":
            return np.linspace(v[0], v[1], nx, dtype=np.float32)[None, :]
        return np.linspace(v[0], v[1], ny, dtype=np.float32)[:, None]

    def t(self, axis: str) -> np.ndarray:
        """0 -> 1 along an axis, broadcastable to the grid."""
        ny, nx = self.shape
        if axis == "x":
            return np.linspace(0, 1, nx, dtype=np.float32)[None, :]
        return np.linspace(0, 1, ny, dtype=np.float32)[:, None]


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


def _noise_ramped(ctx: _Ctx, purpose: str, period: Any, axis: str, octaves: int = 1) -> np.ndarray:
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


def _band(ctx: _Ctx, dist_px: np.ndarray, width_m: Any) -> np.ndarray:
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


def _rocks(ctx: _Ctx, height_name: str, feature_name: str, purpose: str = "rocks") -> np.ndarray:
    """Rock texture: the positive part of two-octave noise, `height` tall at the peaks."""
    n = _noise_ramped(ctx, purpose, ctx.params[feature_name], ctx.axes[feature_name], 2)
    return np.maximum(n, 0.0) * ctx.ramp(height_name)


# --------------------------------------------------------------------------- families


def _flat(ctx: _Ctx) -> np.ndarray:
    return np.full(ctx.shape, ctx.params["height_m"], np.float32)


def _bumps(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "bumps", p["period_m"], "y", p["octaves"])
    if p["positive"]:  # k*max(n, 0): bumps on flat ground
        n = np.maximum(n, 0.0)
    return n * ctx.ramp("height_m", "x")


def _holes(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "holes", p["period_m"], "y")
    thr = _quantile_threshold(n, ctx.ramp("fill", "y"))
    return -(n > thr).astype(np.float32) * ctx.ramp("depth_m", "x")


def _steps(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    n = _noise_ramped(ctx, "steps", p["period_m"], "y")
    # Terrace edges at equal-area quantiles; levels = 1 is k*sign(n), one step on n = 0.
    thr = _quantile_threshold(n, np.arange(p["levels"], 0, -1) / (p["levels"] + 1))
    level = np.searchsorted(np.atleast_1d(thr), n, side="left").astype(np.float32)
    return level * ctx.ramp("step_m", "x")


def _rails(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "rails", p["spacing_m"], "y"))
    return -_band(ctx, d, ctx.ramp("width_m", "y")).astype(np.float32) * ctx.ramp("depth_m", "x")


def _bars(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "bars", p["spacing_m"], "y"))
    return _band(ctx, d, ctx.ramp("width_m", "y")).astype(np.float32) * ctx.ramp("height_m", "x")


def _walls(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    d = _zero_line_distance(_noise_ramped(ctx, "walls", p["spacing_m"], "y"))
    wall = _band(ctx, d, p["thickness_m"])
    # Openings: where a second noise is high, the wall is cut; the open fraction ramps in y.
    g = _noise_ramped(ctx, "gaps", p["gap_period_m"], "y")
    wall &= g <= _quantile_threshold(g, ctx.ramp("gap_fraction", "y"))
    return wall.astype(np.float32) * ctx.ramp("height_m", "x")


def _slope(ctx: _Ctx) -> np.ndarray:
    p = ctx.params
    hills = _noise_ramped(ctx, "slope", p["period_m"], "y") * ctx.ramp("height_m", "x")
    return hills + _rocks(ctx, "rocks_m", "rock_feature_m")


def _ramps(ctx: _Ctx) -> np.ndarray:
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


def _rock_texture(ctx: _Ctx) -> np.ndarray:
    base = ctx.extra.get("base")
    r = _rocks(ctx, "height_m", "feature_m")
    return r if base is None else base + r


def _import(ctx: _Ctx) -> np.ndarray:
    return _import_heights(ctx)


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

_TOP_FIELDS = {"family", "seed", "size_m", "resolution_m", "params", "height_scales", "description"}
_IMPORT_SUFFIXES = (".png", ".npy", ".npz", ".tif", ".tiff")


# --------------------------------------------------------------------------- specs


def _resolve_file(spec_path: Path, name: str) -> Path:
    """A spec's data file: relative to the spec, or `matplotlib:<name>` for its sample data."""
    if name.startswith("matplotlib:"):
        # Located without importing matplotlib, so catalog() stays fast.
        mpl = importlib.util.find_spec("matplotlib")
        root = Path(mpl.origin).parent if mpl and mpl.origin else Path("/nonexistent")
        return root / "mpl-data" / "sample_data" / name.split(":", 1)[1]
    p = Path(name)
    return p if p.is_absolute() else spec_path.parent / p


def _validate(
    spec: Any, spec_path: Path, prefix: str = "", stack: tuple[Path, ...] = ()
) -> dict[str, Any]:
    if not isinstance(spec, dict):
        raise SpecError(f"{spec_path}: expected a mapping of fields, got {type(spec).__name__}")
    for key in spec:
        if key not in _TOP_FIELDS:
            raise _err(
                spec_path, prefix + str(key), f"unknown field; a spec has {sorted(_TOP_FIELDS)}"
            )
    family = spec.get("family")
    if family is None:
        raise _err(spec_path, prefix + "family", "missing")
    if family not in FAMILIES:
        raise _err(
            spec_path, prefix + "family", f"is '{family}', expected one of {sorted(FAMILIES)}"
        )
    out: dict[str, Any] = {"family": family, "description": spec.get("description", "")}

    seed = spec.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _err(spec_path, prefix + "seed", f"expected an integer >= 0, got {seed!r}")
    out["seed"] = seed
    if "resolution_m" not in spec:
        raise _err(spec_path, prefix + "resolution_m", "missing")
    res = _check_scalar(spec["resolution_m"], "positive", spec_path, prefix + "resolution_m")
    out["resolution_m"] = res

    size = spec.get("size_m")
    if size is None and family != "import":
        raise _err(spec_path, prefix + "size_m", "missing")
    if size is not None:
        if not isinstance(size, list) or len(size) != 2:
            raise _err(spec_path, prefix + "size_m", f"expected [x, y] in metres, got {size!r}")
        size = [_check_scalar(s, "positive", spec_path, prefix + "size_m") for s in size]
        px = [s / res for s in size]
        for s, n in zip(size, px, strict=True):
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise _err(
                    spec_path,
                    prefix + "resolution_m",
                    f"{res} m/px does not divide size {s} m into whole pixels ({n:.3f})",
                )
        samples = (round(px[0]) + 1) * (round(px[1]) + 1)
        if samples > MAX_GENERATED_SAMPLES:
            raise _err(
                spec_path,
                prefix + "size_m",
                f"{samples} samples is over the generator's limit {MAX_GENERATED_SAMPLES}",
            )
    out["size_m"] = size

    scales = spec.get("height_scales", [1.0])
    if not isinstance(scales, list) or not scales:
        raise _err(spec_path, prefix + "height_scales", f"expected a list, got {scales!r}")
    out["height_scales"] = [
        _check_scalar(s, "positive", spec_path, prefix + "height_scales") for s in scales
    ]
    if len(set(out["height_scales"])) != len(scales):
        raise _err(spec_path, prefix + "height_scales", f"repeats a value: {scales}")

    params = spec.get("params", {}) or {}
    if not isinstance(params, dict):
        raise _err(spec_path, prefix + "params", "must be a mapping of parameter: value")
    decl = FAMILIES[family].params
    for key in params:
        if key not in decl:
            raise _err(
                spec_path,
                f"{prefix}params.{key}",
                f"unknown parameter of family '{family}'; it has {sorted(decl)}",
            )
    checked: dict[str, Any] = {}
    for key, p in decl.items():
        fld = f"{prefix}params.{key}"
        if key not in params or params[key] is None:
            if p.default is REQUIRED:
                raise _err(spec_path, fld, f"missing (required by family '{family}')")
            checked[key] = p.default
        else:
            checked[key] = _check_param(p, params[key], spec_path, fld)
    out["params"] = checked

    if family == "import":
        _check_import(out, spec_path, prefix)
    if family == "rocks" and checked["base"] is not None:
        checked["base"] = _check_base(checked["base"], out, spec_path, prefix, stack)
    return out


def _check_import(spec: dict[str, Any], spec_path: Path, prefix: str) -> None:
    p = spec["params"]
    path = _resolve_file(spec_path, p["file"])
    if path.suffix.lower() not in _IMPORT_SUFFIXES:
        raise _err(
            spec_path,
            prefix + "params.file",
            f"'{p['file']}' has an unsupported type; use one of {list(_IMPORT_SUFFIXES)}",
        )
    if not path.is_file():
        raise _err(spec_path, prefix + "params.file", f"file {path} does not exist")
    if path.suffix.lower() == ".png" and p["height_scale_m"] is None:
        raise _err(
            spec_path,
            prefix + "params.height_scale_m",
            "required for PNG files (metres at the full-scale pixel value)",
        )
    if path.suffix.lower() != ".png" and p["height_scale_m"] is not None:
        raise _err(
            spec_path,
            prefix + "params.height_scale_m",
            "applies to PNG files only; use vertical_scale",
        )


def _check_base(
    base: Any, parent: dict[str, Any], spec_path: Path, prefix: str, stack: tuple[Path, ...]
) -> dict[str, Any]:
    fld = prefix + "params.base"
    if isinstance(base, str):
        base_path = _resolve_file(spec_path, base)
        if not base_path.is_file():
            raise _err(spec_path, fld, f"base spec {base_path} does not exist")
        if base_path.resolve() in stack or base_path.resolve() == spec_path.resolve():
            raise _err(spec_path, fld, f"base spec {base_path} refers back to itself")
        b = load_spec(base_path, _stack=(*stack, spec_path.resolve()))
        b["_path"] = base_path
        if b["height_scales"] != [1.0]:
            raise _err(spec_path, fld, f"base spec {base_path} lists several height_scales")
    elif isinstance(base, dict):
        inline = {
            "seed": parent["seed"] + 1,
            **base,
            "size_m": parent["size_m"],
            "resolution_m": parent["resolution_m"],
        }
        b = _validate(inline, spec_path, fld + ".", stack)
        b["_path"] = spec_path
    else:
        raise _err(spec_path, fld, f"expected a spec path or an inline spec, got {base!r}")
    if (
        b["family"] == "import"
        or b["size_m"] != parent["size_m"]
        or (b["resolution_m"] != parent["resolution_m"])
    ):
        raise _err(
            spec_path,
            fld,
            "the base map must be procedural with the same size_m and "
            f"resolution_m ({parent['size_m']} m, {parent['resolution_m']})",
        )
    return b


def load_spec(spec_path: str | os.PathLike, _stack: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Read and check a spec; returns it with every parameter filled in (defaults included).

    Fast: it checks that an imported file exists but does not read it.
    """
    spec_path = Path(spec_path)
    if not spec_path.is_file():
        raise SpecError(f"{spec_path}: map spec does not exist")
    try:
        spec = yaml.load(spec_path.read_text(), Loader=_LOADER)
    except yaml.YAMLError as e:
        raise SpecError(f"{spec_path}: not valid YAML: {e}") from e
    return _validate(spec, spec_path, "", _stack)


def catalog(maps_dir: str | os.PathLike) -> dict[str, MapEntry]:
    """Every map the specs under `maps_dir` define, by name. Reads specs only (fast)."""
    entries: dict[str, MapEntry] = {}
    for spec_path in sorted(Path(maps_dir).rglob("*.yaml")):
        spec = load_spec(spec_path)
        scales = spec["height_scales"]
        for scale in scales:
            name = spec_path.stem if len(scales) == 1 else f"{spec_path.stem}_x{scale:g}"
            if name in entries:
                raise SpecError(
                    f"{spec_path}: map name '{name}' already defined by {entries[name].spec_path}"
                )
            entries[name] = MapEntry(name, spec_path, float(scale))
    return entries


def spec_inputs(spec_path: str | os.PathLike) -> list[str]:
    """Every file a map depends on: the spec, base specs it lays rocks over, imported data.

    For a workflow rule's input, so editing a base spec or replacing a DEM reruns the map.
    Reads specs only (fast enough for the Snakefile's parse time).
    """
    spec_path = Path(spec_path)
    out = [str(spec_path)]

    def walk(s: dict[str, Any], path: Path) -> None:
        p = s["params"]
        if s["family"] == "import":
            out.append(str(_resolve_file(path, p["file"])))
            side = _resolve_file(path, p["file"]).with_suffix(".json")
            if p["file"].lower().endswith(".npy") and side.is_file():
                out.append(str(side))
        base = p.get("base") if s["family"] == "rocks" else None
        if base is not None:
            if base["_path"] != path:
                out.append(str(base["_path"]))
            walk(base, base["_path"])

    walk(load_spec(spec_path), spec_path)
    return list(dict.fromkeys(out))


# --------------------------------------------------------------------------- generation


def _shape_of(spec: dict[str, Any]) -> tuple[int, int]:
    res = spec["resolution_m"]
    sx, sy = spec["size_m"]
    return (round(sy / res) + 1, round(sx / res) + 1)


def _heights(spec: dict[str, Any], spec_path: Path) -> np.ndarray:
    fam = FAMILIES[spec["family"]]
    extra: dict[str, Any] = {"spec": spec}
    if spec["family"] == "rocks" and spec["params"]["base"] is not None:
        b = spec["params"]["base"]
        extra["base"] = _heights(b, b["_path"])
    shape = _shape_of(spec) if spec["size_m"] is not None else (0, 0)
    axes = {k: (p.axis or "x") for k, p in fam.params.items()}
    ctx = _Ctx(shape, spec["resolution_m"], spec["params"], spec["seed"], spec_path, axes, extra)
    return fam.func(ctx)


def generate(spec_path: str | os.PathLike, height_scale: float = 1.0) -> Heightmap:
    """The map a spec defines, at one of its height scales; float32 metres, origin (0, 0)."""
    spec_path = Path(spec_path)
    spec = load_spec(spec_path)
    heights = np.asarray(_heights(spec, spec_path), np.float32) * np.float32(height_scale)
    if not np.isfinite(heights).all():
        bad = int((~np.isfinite(heights)).sum())
        fld = "params.file" if spec["family"] == "import" else "params"
        raise _err(spec_path, fld, f"gives {bad} NaN or infinite heights")
    meta = {
        "spec": str(spec_path),
        "family": spec["family"],
        "seed": spec["seed"],
        "height_scale": float(height_scale),
        "params": {k: v for k, v in spec["params"].items() if k != "base"},
    }
    if spec["family"] == "import":
        meta.update(spec.get("_import_meta", {}))
    if spec["description"]:
        meta["description"] = spec["description"]
    return Heightmap(heights, spec["resolution_m"], (0.0, 0.0), meta=meta)


# --------------------------------------------------------------------------- imports


def _read_file(
    path: Path, p: dict[str, Any], spec_path: Path
) -> tuple[np.ndarray, list[float] | None, str]:
    """Raw heights in file units, the resolution the file states (if any), and row 0's edge."""
    fld = "params.file"
    suffix = path.suffix.lower()
    if suffix == ".png":
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise _err(spec_path, fld, f"{path} is not a readable PNG")
        if img.ndim == 3:
            chans = img[..., :3]
            if not (chans == chans[..., :1]).all():
                raise _err(spec_path, fld, f"{path} is a colour PNG; heights must be grey")
            img = chans[..., 0]
        if img.dtype not in (np.uint8, np.uint16):
            raise _err(spec_path, fld, f"{path} is {img.dtype}; expected 8- or 16-bit")
        full = float(np.iinfo(img.dtype).max)
        return img.astype(np.float64) / full * p["height_scale_m"], None, "north"
    if suffix == ".npy":
        arr = np.load(path, allow_pickle=False)
        stated = None
        side = path.with_suffix(".json")
        if side.is_file():  # a Heightmap saved by this package states its resolution
            import json

            info = json.loads(side.read_text())
            if "resolution_m" in info:
                stated = [float(info["resolution_m"])] * 2
        return arr, stated, "south"
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as z:
            key = p["key"] or (
                "elevation" if "elevation" in z.files else (z.files[0] if len(z.files) == 1 else "")
            )
            if key not in z.files:
                raise _err(
                    spec_path, "params.key", f"'{p['key']}' is not in {path}; it holds {z.files}"
                )
            return z[key], None, "north"
    # GeoTIFF (or a plain TIFF)
    import tifffile

    with tifffile.TiffFile(path) as tif:
        arr = tif.pages[0].asarray()
        stated = None
        geo = tif.geotiff_metadata or {}
        scale = geo.get("ModelPixelScale")
        model = int(geo.get("GTModelTypeGeoKey", 1))
        unit = {9001: 1.0, 9002: 0.3048, 9003: 1200 / 3937}.get(
            int(geo.get("ProjLinearUnitsGeoKey", 9001))
        )
        if scale is not None and model == 1 and unit is not None:  # projected, metric
            stated = [float(scale[0]) * unit, float(scale[1]) * unit]
        nodata = tif.pages[0].tags.get(42113)  # GDAL_NODATA
        if nodata is not None:
            arr = arr.astype(np.float64)
            arr[arr == float(str(nodata.value).strip("\x00"))] = np.nan
    return arr, stated, "north"


def _import_heights(ctx: _Ctx) -> np.ndarray:
    p, spec_path = ctx.params, ctx.spec_path
    spec = ctx.extra["spec"]
    path = _resolve_file(spec_path, p["file"])
    if not path.is_file():
        raise _err(spec_path, "params.file", f"file {path} does not exist")
    try:
        raw, stated, row0 = _read_file(path, p, spec_path)
    except SpecError:
        raise
    except Exception as e:  # a corrupt file: say which spec and field led to it
        raise _err(spec_path, "params.file", f"cannot read {path}: {e}") from e
    raw = np.asarray(raw)
    if raw.ndim != 2 or min(raw.shape) < 2 or not np.issubdtype(raw.dtype, np.number):
        raise _err(
            spec_path,
            "params.file",
            f"{path} holds a {raw.dtype} array of shape {raw.shape}; expected 2-D heights",
        )
    bad = int((~np.isfinite(raw)).sum()) if np.issubdtype(raw.dtype, np.floating) else 0
    if bad:
        raise _err(spec_path, "params.file", f"{path} has {bad} NaN, infinite or no-data heights")

    given = p["file_resolution_m"]
    if stated is not None and given is not None and not np.allclose(stated, given, rtol=1e-6):
        raise _err(
            spec_path,
            "params.file_resolution_m",
            f"{given} m/px does not match the file {path}, which states {stated} m/px",
        )
    native = given if given is not None else stated
    if native is None:
        raise _err(
            spec_path,
            "params.file_resolution_m",
            f"missing: {path.name} does not state its pixel size",
        )
    dx, dy = (v * p["horizontal_scale"] for v in native)

    if (p["row0"] if p["row0"] != "auto" else row0) == "north":
        raw = raw[::-1]  # our row 0 is the low-y (south) edge
    h = raw.astype(np.float64) * p["vertical_scale"]

    res = spec["resolution_m"]
    ny_f, nx_f = h.shape
    # Node-aligned resampling: output sample i sits at file coordinate i*res/dx; the map keeps
    # the whole nodes that fit inside the file's extent.
    nx = int(np.floor((nx_f - 1) * dx / res + 1e-6)) + 1
    ny = int(np.floor((ny_f - 1) * dy / res + 1e-6)) + 1
    if min(nx, ny) < 2:
        raise _err(spec_path, "resolution_m", f"{res} m/px leaves fewer than 2 samples")
    if nx * ny > MAX_GENERATED_SAMPLES:
        raise _err(
            spec_path,
            "resolution_m",
            f"{nx}x{ny} samples is over the generator's limit {MAX_GENERATED_SAMPLES}",
        )
    if (nx, ny) != (nx_f, ny_f) or not (np.isclose(dx, res) and np.isclose(dy, res)):
        mx = (np.arange(nx, dtype=np.float32) * np.float32(res / dx))[None, :].repeat(ny, 0)
        my = (np.arange(ny, dtype=np.float32) * np.float32(res / dy))[:, None].repeat(nx, 1)
        # Cubic when upsampling keeps DEM slopes continuous; area-like when shrinking.
        interp = cv2.INTER_CUBIC if min(dx, dy) >= res else cv2.INTER_LINEAR
        src = h.astype(np.float32)
        if min(dx, dy) < res:  # pre-blur to avoid aliasing when shrinking
            k = max(1, int(round(res / min(dx, dy))))
            src = cv2.blur(src, (k, k), borderType=cv2.BORDER_REPLICATE)
        h = cv2.remap(src, mx, my, interp, borderMode=cv2.BORDER_REPLICATE)
    if p["subtract_min"]:  # after resampling, so cubic overshoot cannot dip below 0
        h = h - h.min()
    h = h + p["offset_m"]
    size = [(nx - 1) * res, (ny - 1) * res]
    if spec["size_m"] is not None and not np.allclose(spec["size_m"], size, atol=res / 2):
        raise _err(
            spec_path,
            "size_m",
            f"{spec['size_m']} m does not match the file: {nx_f}x{ny_f} px at "
            f"{[dx, dy]} m/px (params.file_resolution_m x horizontal_scale) "
            f"give {size[0]:g} x {size[1]:g} m",
        )
    spec["_import_meta"] = {
        "source_file": str(path),
        "source_shape": [ny_f, nx_f],
        "source_resolution_m": list(native),
        "horizontal_scale": p["horizontal_scale"],
        "vertical_scale": p["vertical_scale"],
    }
    return h.astype(np.float32)


# --------------------------------------------------------------------------- previews


def hillshade(hm: Heightmap, azimuth_deg: float = 315.0, altitude_deg: float = 45.0) -> np.ndarray:
    """uint8 shaded relief, north (+y) up, for previews."""
    gy, gx = np.gradient(hm.heights.astype(np.float64), hm.resolution)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    az, alt = np.radians(azimuth_deg), np.radians(altitude_deg)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return (np.clip(shade, 0, 1) * 255).astype(np.uint8)[::-1]


def preview_image(hm: Heightmap) -> np.ndarray:
    """BGR hillshade tinted by height (low blue, high yellow), north up."""
    h = hm.heights
    span = float(h.max() - h.min())
    norm = ((h - h.min()) / span * 255).astype(np.uint8) if span > 0 else np.zeros_like(h, np.uint8)
    tint = cv2.applyColorMap(norm[::-1], cv2.COLORMAP_VIRIDIS).astype(np.float32)
    shade = hillshade(hm).astype(np.float32)[..., None] / 255.0
    return np.clip(tint * (0.35 + 0.65 * shade), 0, 255).astype(np.uint8)


def _write_png(path: str | os.PathLike, img: np.ndarray) -> None:
    from .io import atomic_path

    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise OSError(f"could not encode {path}")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.tobytes())


def build(spec_path: str, height_scale: float, out_npy: str, preview_png: str) -> Heightmap:
    """Generate one map, save heights + sidecar and a hillshade preview, atomically."""
    hm = generate(spec_path, height_scale)
    hm.save(out_npy)
    _write_png(preview_png, preview_image(hm))
    return hm


def contact_sheet(inputs: list[str], out: str, thumb_px: int = 220, columns: int = 0) -> None:
    """One PNG of every map's preview, labelled with its name, size and height range."""
    if not inputs:
        raise ValueError("contact sheet: no input maps")
    columns = columns or min(len(inputs), 8)
    label_h = 34
    tiles = []
    for path in inputs:
        hm = Heightmap.load(path, mmap=True)
        img = preview_image(hm)
        s = thumb_px / max(img.shape[:2])
        img = cv2.resize(
            img,
            (max(1, round(img.shape[1] * s)), max(1, round(img.shape[0] * s))),
            interpolation=cv2.INTER_AREA,
        )
        tile = np.full((thumb_px + label_h, thumb_px, 3), 255, np.uint8)
        tile[: img.shape[0], : img.shape[1]] = img
        sx, sy = hm.size_m
        lines = [
            Path(path).stem,
            f"{sx:.3g}x{sy:.3g} m  {hm.heights.min():.2f}..{hm.heights.max():.2f} m",
        ]
        for k, text in enumerate(lines):
            cv2.putText(
                tile,
                text,
                (2, thumb_px + 13 + 15 * k),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.38,
                (0, 0, 0),
                1,
                cv2.LINE_AA,
            )
        tiles.append(tile)
    rows = -(-len(tiles) // columns)
    blank = np.full_like(tiles[0], 255)
    tiles += [blank] * (rows * columns - len(tiles))
    pad = 4
    tiles = [
        cv2.copyMakeBorder(t, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=(255,) * 3)
        for t in tiles
    ]
    sheet = np.vstack([np.hstack(tiles[r * columns : (r + 1) * columns]) for r in range(rows)])
    _write_png(out, sheet)
