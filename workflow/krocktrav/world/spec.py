"""Map specs: the YAML files under ``maps/`` that define each terrain.

A spec names a generator family, its parameters, a seed, the size in metres and the
resolution in m/px (``maps/README.md`` documents every field). A spec may list several
``height_scales``; each becomes its own map named ``<stem>_x<scale>``.

One validator checks a spec: a JSON schema generated from the families' parameter
declarations (`krocktrav.world.families`), plus the few checks a schema cannot state
(whole pixels, files that must exist, base specs). Every error names the file and field.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from krocktrav.config import YAML_LOADER
from krocktrav.errors import SpecError
from krocktrav.world.dem import IMPORT_SUFFIXES, resolve_file
from krocktrav.world.families import FAMILIES, REQUIRED, Param
from krocktrav.world.heightmap import MAX_GENERATED_SAMPLES

# A map name reaches file paths, wildcards and shell lines: letters, digits, '_', '-', and
# '.' (height scales such as _x1.5), starting with a letter or digit.
NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]*"
_NAME = re.compile(rf"^{NAME_PATTERN}$")


@dataclass(frozen=True)
class MapEntry:
    name: str
    spec_path: Path
    height_scale: float
    spawn: str | None = None  # the spec's spawn strategy; None: the config's simulation.spawn


# --------------------------------------------------------------------------- the schema

SPAWN_STRATEGIES = ("random", "flat")
_FINITE = {"type": "number", "finite": True}
_POSITIVE = {**_FINITE, "exclusiveMinimum": 0}
_BOUNDS = {
    "number": {},
    "positive": {"exclusiveMinimum": 0},
    "nonneg": {"minimum": 0},
    "fraction": {"minimum": 0, "maximum": 1},
}


def _pair(item: dict) -> dict:
    return {"type": "array", "items": item, "minItems": 2, "maxItems": 2}


def param_schema(p: Param) -> dict:
    """The JSON schema of one family parameter."""
    if p.kind in _BOUNDS:
        one = {**_FINITE, **_BOUNDS[p.kind]}
        return {"anyOf": [one, _pair(one)]} if p.axis else one
    return {
        "int": {"type": "integer", "minimum": 1},
        "bool": {"type": "boolean"},
        "choice": {"enum": list(p.choices)},
        "str": {"type": "string", "minLength": 1},
        "res": {
            "anyOf": [{**_FINITE, "exclusiveMinimum": 0}, _pair({**_FINITE, "exclusiveMinimum": 0})]
        },
        "base": {"type": ["string", "object"]},
    }[p.kind]


def params_schema(family: str) -> dict:
    decl = FAMILIES[family].params
    return {
        "type": "object",
        "additionalProperties": False,
        "properties": {k: {"anyOf": [param_schema(p), {"type": "null"}]} for k, p in decl.items()},
        "required": [k for k, p in decl.items() if p.default is REQUIRED],
    }


SPEC_SCHEMA: dict = {
    "type": "object",
    "additionalProperties": False,
    "required": ["family", "seed", "resolution_m"],
    "properties": {
        "family": {"enum": sorted(FAMILIES)},
        "description": {"type": "string"},
        "seed": {"type": "integer", "minimum": 0},
        "resolution_m": {**_FINITE, "exclusiveMinimum": 0},
        "size_m": _pair({**_FINITE, "exclusiveMinimum": 0}),
        "height_scales": {
            "type": "array",
            "items": {**_FINITE, "exclusiveMinimum": 0},
            "minItems": 1,
            "uniqueItems": True,
        },
        "params": {"type": ["object", "null"]},
        # Where episodes start: anywhere (random) or on flat ground only (flat: obstacle
        # maps such as holes, where random spawns land tilted in a hole).
        "spawn": {"enum": list(SPAWN_STRATEGIES)},
    },
}


def _finite(validator, value, instance, schema):
    if value and isinstance(instance, float) and not math.isfinite(instance):
        yield jsonschema.ValidationError(f"{instance!r} is not a finite number")


_Validator = jsonschema.validators.extend(jsonschema.Draft202012Validator, {"finite": _finite})


@functools.cache
def _validator(family: str | None) -> jsonschema.protocols.Validator:
    return _Validator(SPEC_SCHEMA if family is None else params_schema(family))


def _check(instance: Any, family: str | None, spec_path: Path, prefix: str) -> None:
    """Raise the first schema error as a SpecError naming the file and field."""
    err = jsonschema.exceptions.best_match(_validator(family).iter_errors(instance))
    if err is None:
        return
    path = [str(p) for p in err.absolute_path]
    if err.validator == "additionalProperties":
        extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
        path.append(str(extra[0]))
        known = sorted(err.schema.get("properties", {}))
        what = "unknown parameter" if family else "unknown field"
        msg = f"{what}; {'family ' + repr(family) + ' has' if family else 'a spec has'} {known}"
    elif err.validator == "required":
        missing = re.match(r"'([^']+)'", err.message)
        path.append(missing.group(1) if missing else "?")
        msg = f"missing (required by family '{family}')" if family else "missing"
    else:
        msg = err.message
    fld = path[0] if path else "<spec>"
    if family is not None:
        fld = "params." + fld
    raise SpecError.at(spec_path, prefix + fld, msg)


# --------------------------------------------------------------------------- specs


def _normalise(p: Param, value: Any) -> Any:
    if value is None:
        return copy.deepcopy(p.default) if p.default is not REQUIRED else None
    if p.kind in _BOUNDS:
        return [float(v) for v in value] if isinstance(value, list) else float(value)
    if p.kind == "res":
        return [float(v) for v in (value if isinstance(value, list) else [value, value])]
    return value


def _validate(
    spec: Any, spec_path: Path, prefix: str = "", stack: tuple[Path, ...] = ()
) -> dict[str, Any]:
    if not isinstance(spec, dict):
        raise SpecError(f"{spec_path}: expected a mapping of fields, got {type(spec).__name__}")
    _check(spec, None, spec_path, prefix)
    family = spec["family"]
    params = spec.get("params") or {}
    _check(params, family, spec_path, prefix)
    decl = FAMILIES[family].params
    out: dict[str, Any] = {
        "family": family,
        "description": spec.get("description", ""),
        "seed": spec["seed"],
        "resolution_m": float(spec["resolution_m"]),
        "height_scales": [float(s) for s in spec.get("height_scales", [1.0])],
        "params": {k: _normalise(p, params.get(k)) for k, p in decl.items()},
        "spawn": spec.get("spawn"),
    }
    size = spec.get("size_m")
    if size is None and family != "import":
        raise SpecError.at(spec_path, prefix + "size_m", "missing")
    if size is not None:
        res = out["resolution_m"]
        size = [float(s) for s in size]
        px = [s / res for s in size]
        for s, n in zip(size, px, strict=True):
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise SpecError.at(
                    spec_path,
                    prefix + "resolution_m",
                    f"{res} m/px does not divide size {s} m into whole pixels ({n:.3f})",
                )
        samples = (round(px[0]) + 1) * (round(px[1]) + 1)
        if samples > MAX_GENERATED_SAMPLES:
            raise SpecError.at(
                spec_path,
                prefix + "size_m",
                f"{samples} samples is over the generator's limit {MAX_GENERATED_SAMPLES}",
            )
    out["size_m"] = size
    if family == "import":
        _check_import(out, spec_path, prefix)
    if family == "rocks" and out["params"]["base"] is not None:
        out["params"]["base"] = _check_base(out["params"]["base"], out, spec_path, prefix, stack)
    return out


def _check_import(spec: dict[str, Any], spec_path: Path, prefix: str) -> None:
    p = spec["params"]
    path = resolve_file(spec_path, p["file"])
    fld = prefix + "params."
    if path.suffix.lower() not in IMPORT_SUFFIXES:
        raise SpecError.at(
            spec_path,
            fld + "file",
            f"'{p['file']}' has an unsupported type; use one of {list(IMPORT_SUFFIXES)}",
        )
    if not path.is_file():
        raise SpecError.at(spec_path, fld + "file", f"file {path} does not exist")
    if path.suffix.lower() == ".png" and p["height_scale_m"] is None:
        raise SpecError.at(
            spec_path,
            fld + "height_scale_m",
            "required for PNG files (metres at the full-scale pixel value)",
        )
    if path.suffix.lower() != ".png" and p["height_scale_m"] is not None:
        raise SpecError.at(
            spec_path, fld + "height_scale_m", "applies to PNG files only; use vertical_scale"
        )


def _check_base(
    base: Any, parent: dict[str, Any], spec_path: Path, prefix: str, stack: tuple[Path, ...]
) -> dict[str, Any]:
    fld = prefix + "params.base"
    if isinstance(base, str):
        base_path = resolve_file(spec_path, base)
        if not base_path.is_file():
            raise SpecError.at(spec_path, fld, f"base spec {base_path} does not exist")
        if base_path.resolve() in stack or base_path.resolve() == spec_path.resolve():
            raise SpecError.at(spec_path, fld, f"base spec {base_path} refers back to itself")
        b = load_spec(base_path, _stack=(*stack, spec_path.resolve()))
        b["_path"] = base_path
        if b["height_scales"] != [1.0]:
            raise SpecError.at(spec_path, fld, f"base spec {base_path} lists several height_scales")
    else:
        inline = {
            "seed": parent["seed"] + 1,
            **base,
            "size_m": parent["size_m"],
            "resolution_m": parent["resolution_m"],
        }
        b = _validate(inline, spec_path, fld + ".", stack)
        b["_path"] = spec_path
    if (
        b["family"] == "import"
        or b["size_m"] != parent["size_m"]
        or (b["resolution_m"] != parent["resolution_m"])
    ):
        raise SpecError.at(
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
        spec = yaml.load(spec_path.read_text(), Loader=YAML_LOADER)
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise SpecError(f"{spec_path}: not valid YAML: {e}") from e
    return _validate(spec, spec_path, "", _stack)


def map_names(spec_path: Path, scales: list[float]) -> list[str]:
    """The map names a spec defines: its file stem, or <stem>_x<scale> per height scale."""
    names = [spec_path.stem] if len(scales) == 1 else [f"{spec_path.stem}_x{s:g}" for s in scales]
    for name in names:
        if not _NAME.match(name):
            raise SpecError(
                f"{spec_path}: map name '{name}' (from the file name) must match "
                f"{NAME_PATTERN}: letters, digits, '_', '-' and '.', starting with a "
                "letter or digit (names become file paths and job wildcards)"
            )
    return names


def catalog(maps_dir: str | os.PathLike) -> dict[str, MapEntry]:
    """Every map the specs under `maps_dir` define, by name. Reads specs only (fast)."""
    entries: dict[str, MapEntry] = {}
    maps_dir = Path(maps_dir)
    if not maps_dir.is_dir():
        raise SpecError(f"{maps_dir}: maps folder does not exist")
    for spec_path in sorted(maps_dir.rglob("*.yaml")):
        spec = load_spec(spec_path)
        scales = spec["height_scales"]
        for name, scale in zip(map_names(spec_path, scales), scales, strict=True):
            if name in entries:
                raise SpecError(
                    f"{spec_path}: map name '{name}' already defined by {entries[name].spec_path}"
                )
            entries[name] = MapEntry(name, spec_path, float(scale), spec["spawn"])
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
            out.append(str(resolve_file(path, p["file"])))
            side = resolve_file(path, p["file"]).with_suffix(".json")
            if p["file"].lower().endswith(".npy") and side.is_file():
                out.append(str(side))
        base = p.get("base") if s["family"] == "rocks" else None
        if base is not None:
            if base["_path"] != path:
                out.append(str(base["_path"]))
            walk(base, base["_path"])

    walk(load_spec(spec_path), spec_path)
    return list(dict.fromkeys(out))
