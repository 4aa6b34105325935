import json
import os
import re
import shlex
import sys

from snakemake.utils import min_version

from krocktrav import config as kconfig
from krocktrav import deps as kdeps
from krocktrav.data import dataset as kdataset
from krocktrav.errors import KrockError
from krocktrav.sim.robot import resolve_urdf
from krocktrav.world import spec as kspec

min_version("9.0")


# The package's CLI lives beside the Python that runs Snakemake (the project's .venv),
# so `.venv/bin/snakemake` works without activating the venv.
envvars:
    "PATH",


os.environ.update(
    PATH=os.path.dirname(sys.executable) + os.pathsep + os.getenv("PATH", "")
)

# Check the whole config before anything runs; errors name the key.
try:
    _checked = kconfig.validate(config, source="config")
except kconfig.ConfigError as e:
    raise WorkflowError(str(e))
config.clear()
config.update(_checked)

R = config["results"]
# Isolation check (tests): with `shadow: minimal` every job runs in a folder holding only
# its declared inputs, so a job that reads an undeclared file fails.
SHADOW = config["shadow"]
try:
    MAPS = kspec.catalog(config["maps_dir"])
    URDF = str(resolve_urdf(config["robot"]["urdf"]))
except KrockError as e:
    raise WorkflowError(str(e))
ROLES = kdataset.roles(list(MAPS), config["maps"], config["dataset"]["validation_by"])
if config["maps"]["calibration"] not in MAPS:
    raise WorkflowError(
        f"config: key 'maps.calibration': map '{config['maps']['calibration']}' "
        f"is not defined in {config['maps_dir']}/"
    )
for _role in ("train", "test"):
    if not ROLES[_role]:
        raise WorkflowError(
            f"config: key 'maps.{_role}': {config['maps'][_role]} match no map "
            f"in {config['maps_dir']}/"
        )
CAL = config["maps"]["calibration"]
STUDY_MAPS = ROLES["train"] + ROLES["validation"] + ROLES["test"]
SWEEP = list(range(len(config["train"]["sweep"])))


def code(command):
    """The package modules `krocktrav <command>` runs (its import closure, krocktrav.deps):
    as a rule's inputs, editing a stage's code reruns that stage and what follows
    (checksummed: touching is not editing)."""
    return kdeps.command_modules(command)


# Faster CPU training: no page-fault storms from glibc returning memory (platform.md).
TORCH_ENV = "MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=4294967296"


wildcard_constraints:
    map="|".join(re.escape(m) for m in MAPS),
    seed=r"\d+",
    point=r"\d+",


def cfg(*sections):
    """The config sections a rule depends on, as one shell-quoted JSON argument.

    Passing them as params makes Snakemake rerun a rule exactly when they change."""
    return shlex.quote(json.dumps({s: config[s] for s in sections}, sort_keys=True))


def spec(wildcards):
    return str(MAPS[wildcards.map].spec_path)


def seeds(map_name):
    return (
        config["simulation"]["calibration_seeds"]
        if map_name == CAL
        else config["simulation"]["seeds"]
    )


# Every (map, seed) advancement job of the study, as parallel lists for expand(..., zip).
ADVANCEMENT_JOBS = {
    "map": [m for m in STUDY_MAPS for s in seeds(m)],
    "seed": [s for m in STUDY_MAPS for s in seeds(m)],
}


def patch_files(maps):
    """Every file of the maps' patch folders: a job that reads patches declares them."""
    return {
        k: expand(f"{R}/patches/{{map}}/{f}", map=maps)
        for k, f in (
            ("patches", "patches.npy"),
            ("samples", "samples.parquet"),
            ("patch_geometry", "geometry.json"),
        )
    }


def patch_dirs(files):
    return [os.path.dirname(f) for f in files]


# Maps whose patches train a model (the validation maps when validation_by is maps).
TRAIN_MAPS = ROLES["train"] + ROLES["validation"]


# Planning (rules/plan.smk): the test maps planned on, the methods, and the keys each
# rule depends on.
PLAN = config["plan"]
PLAN_MAPS = kdataset.match(ROLES["test"], PLAN["maps"])


def plan_maps():
    """The plan maps; none is an error only when planning is asked for (a study with other
    test maps than config.yaml's plan.maps still runs)."""
    if not PLAN_MAPS:
        raise WorkflowError(
            f"config: key 'plan.maps': {PLAN['maps']} match no test map (maps.test: "
            f"{ROLES['test']})"
        )
    return PLAN_MAPS


PLAN_METHODS = PLAN["methods"]
# The maps drawn behind the paths, and the plan shown walking in the GIF.
PLAN_BACKGROUND = next(
    (m for m in ("network", "terrain", "truth") if m in PLAN_METHODS), None
)
PLAN_GIF_METHOD = next((m for m in PLAN_METHODS if m != "straight"), PLAN_METHODS[0])


def plan_cfg(keys, *sections):
    """Only the plan keys a rule uses (and whole sections), as one shell-quoted JSON
    argument: changing the time limit does not redraw the pairs."""
    obj = {"plan": {k: PLAN[k] for k in keys}, **{s: config[s] for s in sections}}
    return shlex.quote(json.dumps(obj, sort_keys=True))


PAIR_KEYS = [
    "seed",
    "pairs_per_map",
    "min_distance_m",
    "max_distance_m",
    "edge_margin_m",
    "hard_below",
    "easy_above",
    "clear_m",
    "terrain",
]
TRIAL_KEYS = ["tolerance_m", "time_limit_s", "stuck_s", "stuck_m", "lookahead_m"]


def oriented_maps(method, map_name):
    """The oriented maps a method plans on: the network's traversability maps (rule
    travmap, issue 13) or the ones the plan stage makes (terrain, truth)."""
    if method == "straight":
        return {}
    base = (
        f"{R}/travmap/{map_name}"
        if method == "network"
        else f"{R}/plan/{map_name}/{method}_maps"
    )
    return {"maps": f"{base}/headings.npy", "maps_info": f"{base}/travmap.json"}


PLAN_TARGETS = (
    [f"{R}/plan/summary.json", f"{R}/plan/summary.csv", f"{R}/plan/walk.gif"]
    + expand(f"{R}/plan/{{map}}/paths.png", map=PLAN_MAPS)
    if PLAN_BACKGROUND
    else [f"{R}/plan/summary.json", f"{R}/plan/summary.csv"]
)
