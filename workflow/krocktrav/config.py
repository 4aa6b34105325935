"""Load the study config and check it against the package's schemas/config.schema.yaml."""

from __future__ import annotations

import copy
import functools
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from krocktrav.errors import ConfigError

# Package data: found the same way in an editable install and in a built wheel.
SCHEMA = resources.files("krocktrav") / "schemas" / "config.schema.yaml"

__all__ = ["ConfigError", "default", "load", "validate", "sweep_points", "typed_overrides"]


# libyaml where installed: the pure-Python loader took 70 ms of every job's start-up for
# the schema alone, and kept the map catalog slow (world.spec reads specs with it too).
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@functools.cache
def _parsed_schema() -> dict:
    return yaml.load(SCHEMA.read_text(), Loader=YAML_LOADER)


def _schema() -> dict:
    """The config schema (a copy: callers may change it)."""
    return copy.deepcopy(_parsed_schema())


def default(*keys: str) -> Any:
    """The schema's default of one key, e.g. default("travmap", "headings"): commands and
    functions that take a config value on their own read its default here, so it is
    written in the schema only."""
    node = _schema()
    for k in keys:
        node = node["properties"][k]
    return node["default"]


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


def _short(message: str, limit: int = 240) -> str:
    """A message quoting a long value (a list of 5000 seeds) cut in the middle."""
    if len(message) <= limit:
        return message
    return f"{message[: limit // 2]} ... {message[-limit // 3 :]}"


def validate(
    config: dict,
    source: str = "config",
    partial: bool = False,
    root: str | os.PathLike | None = None,
) -> dict:
    """Return a copy of `config` with defaults filled; raise ConfigError naming the key.

    `partial` accepts a subset of the sections (what a workflow rule passes to the CLI).
    `root` is the project folder (the Snakefile's; default the working directory): the
    results folder may be neither it, nor above it, nor in one of its source folders."""
    config = copy.deepcopy(config)
    schema = _schema()
    if partial:
        schema["required"] = []
    # NaN passes every `minimum`/`maximum` of the schema (each comparison with NaN is
    # false) and inf passes every `minimum`: refuse both first, wherever they are.
    lines = [f"{source}: {p}" for p in _not_finite(config)]
    # Check before filling defaults so that messages refer to what the user wrote.
    errors = sorted(
        jsonschema.Draft202012Validator(schema).iter_errors(config),
        key=lambda e: list(map(str, e.absolute_path)),
    )
    lines += [f"{source}: {_key(e)}: {_short(e.message)}" for e in errors]
    if lines:
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines))
    given = set(config)
    _fill_defaults(config, schema)
    # A rule passes only the sections it uses: relate only those (a default episode_s
    # must not refuse the study's window_s).
    checked = {k: v for k, v in config.items() if not partial or k in given}
    problems = _cross_checks(checked, Path(root) if root is not None else Path.cwd())
    if problems:
        lines = [f"{source}: {p}" for p in problems]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines))
    return config


def _not_finite(node: Any, path: str = "") -> list[str]:
    """Every NaN or infinite number in the config, by key ('train.sweep.0.lr.0')."""
    if isinstance(node, dict):
        items = node.items()
    elif isinstance(node, list):
        items = enumerate(node)
    else:
        if isinstance(node, float) and not math.isfinite(node):
            return [f"key '{path}': {node} is not a finite number"]
        return []
    out = []
    for k, v in items:
        out += _not_finite(v, f"{path}.{k}" if path else str(k))
    return out


# Folders of the project that hold its sources: results written there would mix outputs
# with code or data (a YAML written under tests/maps/ would become a map spec).
SOURCE_DIRS = (
    "workflow",
    "tests",
    "robots",
    "configs",
    "docs",
    "envs",
    "profiles",
    "scripts",
    "benchmarks",
    "maps",
    ".ci",
    ".git",
    ".venv",
    ".snakemake",
)
# At most this many sweep points (training jobs): a typo in a grid must not plan years.
MAX_SWEEP_POINTS = 1000


def _results_problem(config: dict, root: Path) -> str | None:
    """Why `results` cannot hold the outputs, or None."""
    results = Path(config["results"]).resolve()
    root = root.resolve()
    what = f"key 'results': {config['results']!r} ({results})"
    if results == root:
        return f"{what} is the project folder; use a folder inside it, e.g. 'results'"
    if root.is_relative_to(results):
        return f"{what} holds the project folder {root}; use a folder inside it or elsewhere"
    sources = [root / d for d in SOURCE_DIRS]
    if "maps_dir" in config:
        sources.append(Path(config["maps_dir"]).resolve())
    for src in sources:
        src = src.resolve()
        if results == src:
            how = "is"
        elif results.is_relative_to(src):
            how = "lies in"
        elif src.is_relative_to(results):
            how = "holds"
        else:
            continue
        return (
            f"{what} {how} the source folder {src}: outputs there would mix with the "
            "sources; use a folder of its own, e.g. 'results'"
        )
    return None


def _cross_checks(config: dict, root: Path) -> list[str]:
    """What a schema cannot say: relations between keys, and where outputs may go.

    Comparisons are written `not (a < b)`, so that they refuse rather than pass if a NaN
    ever gets here (every comparison with NaN is false)."""
    out = []
    for key in ("results", "maps_dir"):
        if key in config and Path(config[key]).resolve() == Path("/"):
            out.append(f"key '{key}': {config[key]!r} is the filesystem root; use a folder")
    if "results" in config and not out and (problem := _results_problem(config, root)):
        out.append(problem)
    sim, adv = config.get("simulation"), config.get("advancement")
    if sim:
        if not sim["settle_s"] < sim["episode_s"]:
            out.append(
                f"key 'simulation.settle_s': {sim['settle_s']} s is not shorter than "
                f"simulation.episode_s ({sim['episode_s']} s): the robot would never walk"
            )
    second = config.get("second_round")
    if sim and second and (both := sorted(set(second["seeds"]) & set(sim["seeds"]))):
        out.append(
            f"key 'second_round.seeds': {both} are first-round seeds too "
            f"(simulation.seeds {sim['seeds']}); a second round needs seeds of its own"
        )
    if second and second["seeds"] and second["spawn"] == "uncertain" and not second["model"]:
        out.append(
            "key 'second_round.model': spawn 'uncertain' needs the first round's model "
            "file (a model.pt of a study without these seeds)"
        )
    if sim and adv:
        walk = sim["episode_s"] - sim["settle_s"]
        if not adv["window_s"] < walk:
            out.append(
                f"key 'advancement.window_s': {adv['window_s']} s does not fit in an episode's "
                f"walking time (simulation.episode_s - settle_s = {walk:g} s)"
            )
    cleaning = config.get("cleaning")
    if sim and cleaning and not cleaning["drop_first_s"] < sim["episode_s"]:
        out.append(
            f"key 'cleaning.drop_first_s': {cleaning['drop_first_s']} s drops every row of "
            f"an episode (simulation.episode_s = {sim['episode_s']} s)"
        )
    patches = config.get("patches")
    if sim and patches and not patches["rate_hz"] <= sim["pose_rate_hz"]:
        out.append(
            f"key 'patches.rate_hz': {patches['rate_hz']} Hz is more than the poses logged "
            f"(simulation.pose_rate_hz = {sim['pose_rate_hz']} Hz)"
        )
    probe = config.get("probe")
    if probe and sim and adv:
        if not probe["episode_s"] > sim["settle_s"] + adv["window_s"]:
            out.append(
                f"key 'probe.episode_s': {probe['episode_s']} s does not hold the settle "
                f"({sim['settle_s']} s), the gait's ramp-in and a {adv['window_s']} s window"
            )
    plan = config.get("plan")
    if plan and not plan["min_distance_m"] <= plan["max_distance_m"]:
        out.append(
            f"key 'plan.min_distance_m': {plan['min_distance_m']} m is more than "
            f"plan.max_distance_m ({plan['max_distance_m']} m): no pair could be drawn"
        )
    train = config.get("train")
    if train:
        # Counted without enumerating: a grid of long lists is refused at once.
        n = sum(math.prod(len(v) for v in grid.values()) for grid in train["sweep"])
        if not n <= MAX_SWEEP_POINTS:
            out.append(
                f"key 'train.sweep': its grids make {n} points (training jobs); "
                f"at most {MAX_SWEEP_POINTS}"
            )
    return out


def _subschema(schema: dict, root: dict, path: list) -> dict | None:
    """The schema of the value at `path` (keys and list indices), or None if unknown."""
    node = schema
    for step in path:
        while "$ref" in node:  # only local refs: "#/$defs/<name>"
            node = root["$defs"][node["$ref"].rsplit("/", 1)[-1]]
        if isinstance(step, int):
            node = node.get("items")
        else:
            node = node.get("properties", {}).get(step)
        if node is None:
            return None
    while "$ref" in node:
        node = root["$defs"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def _wants_string(node: dict) -> bool:
    types = node.get("type", [])
    types = [types] if isinstance(types, str) else types
    enum = node.get("enum", [])
    return "string" in types or any(isinstance(v, str) for v in enum) or not (types or enum)


def typed_overrides(config: dict, overrides: dict) -> dict:
    """`config` with the nested strings of Snakemake's `--config` read as YAML where the
    schema wants no string.

    Snakemake reads `--config "train={epochs: 3}"` with YAML's BaseLoader: every nested
    scalar is a string ('3'), which the schema would refuse ("'3' is not of type
    'integer'"). The same values in a config file are numbers, and so they are here."""
    root = _schema()
    config = copy.deepcopy(config)

    def walk(over: Any, cur: Any, path: list) -> Any:
        if isinstance(over, dict) and isinstance(cur, dict):
            for k, v in over.items():
                if k in cur:
                    cur[k] = walk(v, cur[k], [*path, k])
            return cur
        if isinstance(over, list) and isinstance(cur, list) and len(over) == len(cur):
            return [walk(o, c, [*path, i]) for i, (o, c) in enumerate(zip(over, cur, strict=True))]
        if len(path) >= 2 and isinstance(cur, str) and cur == over:
            node = _subschema(root, root, path)
            if node is not None and not _wants_string(node):
                try:
                    return yaml.safe_load(cur)
                except yaml.YAMLError:
                    return cur  # the schema names the key and what it expected
        return cur

    return walk(overrides, config, [])


def test_seeds(sim: dict, map_name: str) -> list[int]:
    """A test map's simulation seeds (one job each): `simulation.test_seeds`, a list for
    every test map or a mapping with the map's own list, else `simulation.seeds`."""
    given = sim["test_seeds"]
    if isinstance(given, dict):
        return given.get(map_name, sim["seeds"])
    return sim["seeds"] if given is None else given


def test_seeds_problems(sim: dict, test_maps: list[str]) -> list[str]:
    """A mapping `simulation.test_seeds` may name test maps only (a typo would otherwise
    leave that map at its default runs without a word)."""
    given = sim["test_seeds"]
    if not isinstance(given, dict):
        return []
    return [
        f"key 'simulation.test_seeds.{m}': '{m}' is not a test map "
        f"(maps.test matches {', '.join(test_maps)})"
        for m in sorted(set(given) - set(test_maps))
    ]


def load(path: str | os.PathLike) -> dict:
    """A config from a YAML file, or from a JSON object of some sections (from a rule)."""
    if isinstance(path, str) and path.lstrip().startswith("{"):
        try:
            raw = json.loads(path)
        except json.JSONDecodeError as e:
            raise ConfigError(f"--config: not a valid JSON object: {e}") from e
        return validate(raw, "--config", partial=True)
    return validate(_read_yaml(Path(path)), str(path))


def _read_yaml(path: Path) -> dict:
    if not path.exists():
        raise ConfigError(f"{path}: config file does not exist")
    try:
        return yaml.load(path.read_text(), Loader=YAML_LOADER) or {}
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML: {e}") from e


def load_files(paths: list[str | os.PathLike]) -> dict:
    """The config of `snakemake --configfile a b ...`: each file updates the ones before
    it, mappings merged key by key as Snakemake merges them; then validated."""

    def update(base: Any, new: dict) -> dict:
        base = dict(base) if isinstance(base, dict) else {}
        for k, v in new.items():
            base[k] = update(base.get(k), v) if isinstance(v, dict) else v
        return base

    raw: dict = {}
    for p in paths:
        raw = update(raw, _read_yaml(Path(p)))
    return validate(raw, " + ".join(map(str, paths)))


# Training keys that are not hyperparameters of a model.
_NOT_HYPERPARAMETERS = ("sweep", "threads", "device", "learning_curve", "ensemble")


# Cached: sweep_points runs once per training job's params, and the schema is fixed.
@functools.cache
def grid_axes() -> tuple[str, ...]:
    """The keys a sweep grid may list, in the order points are enumerated (the first
    varies slowest): the schema's `train.sweep` items, in their order."""
    train = _schema()["properties"]["train"]["properties"]
    return tuple(train["sweep"]["items"]["properties"])


@functools.cache
def hyperparameters() -> tuple[str, ...]:
    """The keys of one training configuration: the model and the schema's `train` keys
    that are not about running the sweep (threads, device, the sweep, the learning curve)."""
    train = _schema()["properties"]["train"]["properties"]
    return ("model", *(k for k in train if k not in _NOT_HYPERPARAMETERS))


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
    order = grid_axes()
    points, seen = [], set()
    for grid in config["train"]["sweep"]:
        axes = [a for a in order if a in grid]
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
