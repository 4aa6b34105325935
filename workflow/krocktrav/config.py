"""Load the study config and check it against the package's schemas/config.schema.yaml."""

from __future__ import annotations

import copy
import json
import os
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from krocktrav.errors import ConfigError

# Package data: found the same way in an editable install and in a built wheel.
SCHEMA = resources.files("krocktrav") / "schemas" / "config.schema.yaml"

__all__ = ["ConfigError", "load", "validate", "sweep_points"]


def _schema() -> dict:
    return yaml.safe_load(SCHEMA.read_text())


def _fill_defaults(instance: Any, schema: dict) -> None:
    """Fill `default`s of object properties, recursively (jsonschema does not)."""
    if not isinstance(instance, dict):
        return
    for key, sub in schema.get("properties", {}).items():
        if key not in instance and "default" in sub:
            instance[key] = copy.deepcopy(sub["default"])
        if key in instance:
            _fill_defaults(instance[key], sub)
            if isinstance(instance[key], list) and "items" in sub:
                for item in instance[key]:
                    _fill_defaults(item, sub["items"])


def _key(error: jsonschema.ValidationError) -> str:
    path = ".".join(str(p) for p in error.absolute_path)
    if error.validator == "additionalProperties":
        extra = sorted(set(error.instance) - set(error.schema.get("properties", {})))
        keys = ", ".join(f"'{'.'.join(filter(None, [path, k]))}'" for k in extra)
        return f"unknown key{'s' if len(extra) > 1 else ''} {keys}"
    if error.validator == "required":
        return f"key '{path or '<top>'}'"
    return f"key '{path}'"


def validate(config: dict, source: str = "config", partial: bool = False) -> dict:
    """Return a copy of `config` with defaults filled; raise ConfigError naming the key.

    `partial` accepts a subset of the sections (what a workflow rule passes to the CLI)."""
    config = copy.deepcopy(config)
    schema = _schema()
    if partial:
        schema["required"] = []
    # Check before filling defaults so that messages refer to what the user wrote.
    errors = sorted(
        jsonschema.Draft202012Validator(schema).iter_errors(config),
        key=lambda e: list(map(str, e.absolute_path)),
    )
    if errors:
        lines = [f"{source}: {_key(e)}: {e.message}" for e in errors]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines))
    _fill_defaults(config, schema)
    problems = _cross_checks(config)
    if problems:
        lines = [f"{source}: {p}" for p in problems]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines))
    return config


def _cross_checks(config: dict) -> list[str]:
    """What a schema cannot say: relations between keys, and folders that must not be '/'."""
    out = []
    for key in ("results", "maps_dir"):
        if key in config and Path(config[key]).resolve() == Path("/"):
            out.append(f"key '{key}': {config[key]!r} is the filesystem root; use a folder")
    sim, adv = config.get("simulation"), config.get("advancement")
    if sim:
        if sim["settle_s"] >= sim["episode_s"]:
            out.append(
                f"key 'simulation.settle_s': {sim['settle_s']} s is not shorter than "
                f"simulation.episode_s ({sim['episode_s']} s): the robot would never walk"
            )
        for key in ("seeds", "calibration_seeds"):
            if len(set(sim[key])) != len(sim[key]):
                out.append(f"key 'simulation.{key}': {sim[key]} repeats a seed")
    if sim and adv:
        walk = sim["episode_s"] - sim["settle_s"]
        if adv["window_s"] >= walk:
            out.append(
                f"key 'advancement.window_s': {adv['window_s']} s does not fit in an episode's "
                f"walking time (simulation.episode_s - settle_s = {walk:g} s)"
            )
    probe = config.get("probe")
    if probe and sim and adv:
        if probe["episode_s"] <= sim["settle_s"] + adv["window_s"]:
            out.append(
                f"key 'probe.episode_s': {probe['episode_s']} s does not hold the settle "
                f"({sim['settle_s']} s), the gait's ramp-in and a {adv['window_s']} s window"
            )
    return out


def load(path: str | os.PathLike) -> dict:
    """A config from a YAML file, or from a JSON object of some sections (from a rule)."""
    if isinstance(path, str) and path.lstrip().startswith("{"):
        try:
            raw = json.loads(path)
        except json.JSONDecodeError as e:
            raise ConfigError(f"--config: not a valid JSON object: {e}") from e
        return validate(raw, "--config", partial=True)
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{path}: config file does not exist")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from e
    return validate(raw, str(path))


# Grid axes in the order points are enumerated (the first varies slowest).
GRID_AXES = ("model", "lr", "seed", "epochs", "tail_epochs", "batch_size", "weight_decay")
# Training keys that are not hyperparameters of a model.
_NOT_HYPERPARAMETERS = ("sweep", "threads", "device", "learning_curve")
# What the baseline's configuration is made of (it has no learning rate or epochs).
_BASELINE_KEYS = ("model", "seed", "baseline")


def _effective(point: dict) -> dict:
    """The point as it is trained: the baseline's network keys are null, so that changing
    a network setting (epochs, lr, ...) neither reruns nor duplicates the baseline."""
    if point["model"] != "hog_rf":
        return point
    return {k: (v if k in _BASELINE_KEYS else None) for k, v in point.items()}


def sweep_points(config: dict) -> list[dict]:
    """The training hyperparameters of each sweep point: the product of each grid's lists
    over the `train` defaults, grid after grid; repeated configurations count once."""
    import itertools

    base = {k: v for k, v in config["train"].items() if k not in _NOT_HYPERPARAMETERS}
    points, seen = [], set()
    for grid in config["train"]["sweep"]:
        axes = [a for a in GRID_AXES if a in grid]
        for values in itertools.product(*(grid[a] for a in axes)):
            point = _effective({**base, **dict(zip(axes, values, strict=True))})
            key = json.dumps(point, sort_keys=True)
            if key not in seen:
                seen.add(key)
                points.append(point)
    return points


def configuration_key(point: dict) -> str:
    """A point's configuration without its seed: points that differ only by seed share it."""
    return json.dumps(_effective({**point, "seed": None}), sort_keys=True)
