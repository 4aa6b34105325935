import json
import os
import re
import shlex
import sys
import zipfile

from snakemake.utils import min_version

from krocktrav import config as kconfig
from krocktrav import deps as kdeps
from krocktrav import params as kparams
from krocktrav.data import dataset as kdataset
from krocktrav.errors import KrockError
from krocktrav.nav.methods import METHODS, TRIAL_KEYS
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

# Check the whole config before anything runs; errors name the key. Nested --config
# values arrive as strings ("train={epochs: 3}" gives '3'): read them as numbers first.
config.update(kconfig.typed_overrides(config, workflow.config_settings.config or {}))
try:
    _checked = kconfig.validate(config, source="config", root=workflow.basedir)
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
for _problem in kconfig.test_seeds_problems(config["simulation"], ROLES["test"]):
    raise WorkflowError(f"config: {_problem}")
# Maps that only get traversability maps: each pattern must match (a typo is an error).
for _glob in config["maps"]["apply"]:
    if not kdataset.match(list(MAPS), [_glob]):
        raise WorkflowError(
            f"config: key 'maps.apply': '{_glob}' matches no map in {config['maps_dir']}/"
        )
APPLY = kdataset.match(list(MAPS), config["maps"]["apply"])
CAL = config["maps"]["calibration"]
STUDY_MAPS = ROLES["train"] + ROLES["validation"] + ROLES["test"]
# Probe maps (hand-made terrain, docs/explain.md): simulated like any map, at their cells.
PROBE_MAPS = kdataset.match(list(MAPS), config["probe"]["maps"])
for _m in PROBE_MAPS:
    if _m in STUDY_MAPS or _m == CAL:
        raise WorkflowError(
            f"config: key 'probe.maps': map '{_m}' also has a study role (train, "
            "validation, test or calibration)"
        )
    if kspec.load_spec(MAPS[_m].spec_path)["family"] != "probe":
        raise WorkflowError(
            f"config: key 'probe.maps': map '{_m}' ({MAPS[_m].spec_path}) is not of "
            "family 'probe'"
        )


# The closures are computed once per change of the package's sources, not in every
# Snakemake process (each shadowed or cluster job parses this file again).
kdeps.use_cache(".snakemake/krocktrav/deps.json")


def code(command):
    """The package modules `krocktrav <command>` runs (its import closure, krocktrav.deps):
    as a rule's inputs, editing a stage's code reruns that stage and what follows
    (checksummed: touching is not editing)."""
    return kdeps.command_modules(command)


# Faster CPU training: no page-fault storms from glibc returning memory to the OS.
TORCH_ENV = "MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=4294967296"


wildcard_constraints:
    map="|".join(re.escape(m) for m in MAPS),
    seed=r"\d+",
    point=r"\d+",
    pct=r"[0-9.]+",


def cfg(*sections):
    """The config sections a rule depends on, as one shell-quoted JSON argument.

    Passing them as params makes Snakemake rerun a rule exactly when they change."""
    return shlex.quote(json.dumps({s: config[s] for s in sections}, sort_keys=True))


def cfg_keys(keys):
    """Only the named keys of config sections ({section: [key, ...]}, a key may be dotted:
    "learning_curve.seed"), as one shell-quoted JSON argument: a job reruns when one of
    them changes, and no other."""
    obj = {}
    for sec, ks in keys.items():
        for k in ks:
            path = [sec, *k.split(".")]
            value, node = config, obj
            for part in path:
                value = value[part]
            for part in path[:-1]:
                node = node.setdefault(part, {})
            node[path[-1]] = value
    return shlex.quote(json.dumps(obj, sort_keys=True))


def spec(wildcards):
    return str(MAPS[wildcards.map].spec_path)


SECOND = config["second_round"]


def seeds(map_name):
    """Simulation seeds (one job each) of a map: test maps may have more runs; training
    maps a second round's (second_round.seeds)."""
    if map_name in ROLES["train"]:
        return first_round_seeds(map_name) + SECOND["seeds"]
    return first_round_seeds(map_name)


def first_round_seeds(map_name):
    """The seeds of a map but a second round's: what fixes the patch geometry (rule
    footprint), so that both rounds and the model that chose the second one's spawns cut
    the same patches."""
    if map_name in PROBE_MAPS:
        return config["probe"]["seeds"]
    sim = config["simulation"]
    if map_name == CAL:
        return sim["calibration_seeds"]
    if map_name in ROLES["test"]:
        return kconfig.test_seeds(sim, map_name)
    return sim["seeds"]


# The first-round model of a second round drawn where it is uncertain: an input file.
SECOND_MODEL = SECOND["model"] or []
if SECOND["seeds"] and SECOND["spawn"] == "uncertain":
    if not os.path.isfile(SECOND_MODEL) or not zipfile.is_zipfile(SECOND_MODEL):
        raise WorkflowError(
            f"config: key 'second_round.model': {SECOND_MODEL} is not a model file "
            f"(a model.pt, torch zip, relative to {os.getcwd()})"
        )
    # This study's own models train on the round they would choose: a cycle.
    if os.path.abspath(SECOND_MODEL).startswith(
        os.path.abspath(f"{R}/models") + os.sep
    ):
        raise WorkflowError(
            f"config: key 'second_round.model': {SECOND_MODEL} is a model of this study "
            f"({R}), which the second round retrains; give another study's model "
            "(configs/second_round_uncertain.yaml)"
        )


def uncertain_job(map_name, seed):
    """A second round's job whose spawns go where the first-round model is uncertain."""
    return (
        SECOND["spawn"] == "uncertain"
        and map_name in ROLES["train"]
        and int(seed) in SECOND["seeds"]
    )


def sim_cfg(map_name, seed):
    """A simulation job's config keys (krocktrav.params: not the seed lists)."""
    obj = kparams.simulate(
        config, map_name in PROBE_MAPS, uncertain=uncertain_job(map_name, seed)
    )
    return shlex.quote(json.dumps(obj, sort_keys=True))


def acquisition(wildcards):
    """A second round's uncertain job reads the first-round model's maps of its map
    (rules/second_round.smk); any other job nothing."""
    if not uncertain_job(wildcards.map, wildcards.seed):
        return []
    return [
        f"{R}/second_round/{wildcards.map}/headings.npy",
        f"{R}/second_round/{wildcards.map}/travmap.json",
    ]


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


# Traversability maps (rules/travmap.smk): every test and apply map, by the study's
# selected model or by a model file from elsewhere (travmap.model); a model is an input.
TRAVMAP_MAPS = sorted(set(ROLES["test"]) | set(APPLY))
# Sweep points p0, p1, ... (config.sweep_points expands the grids); rules/train.smk
# trains them.
_models = [hp["model"] for hp in kconfig.sweep_points(config)]
POINTS = [f"p{i}" for i in range(len(_models))]
if config["travmap"]["model"] in _models:  # a model name: its first sweep point
    config["travmap"]["model"] = f"p{_models.index(config['travmap']['model'])}"
if config["travmap"]["model"] == "selected":
    TRAVMAP_MODEL = f"{R}/models/selected/model.pt"
    TRAVMAP_RUN_INFO = [f"{R}/models/selected.json"]
elif re.fullmatch(r"p\d+", config["travmap"]["model"]):  # a sweep point of this study
    if config["travmap"]["model"] not in POINTS:
        raise WorkflowError(
            f"config: key 'travmap.model': '{config['travmap']['model']}' is not a sweep "
            f"point (train.sweep has p0..p{len(POINTS) - 1})"
        )
    TRAVMAP_MODEL = f"{R}/models/{config['travmap']['model']}/model.pt"
    TRAVMAP_RUN_INFO = [f"{R}/models/{config['travmap']['model']}/metrics.json"]
else:
    TRAVMAP_MODEL = config["travmap"]["model"]
    if not os.path.isfile(TRAVMAP_MODEL):
        raise WorkflowError(
            f"config: key 'travmap.model': model file {TRAVMAP_MODEL} does not exist "
            f"(expected 'selected', a model of train.sweep ({', '.join(sorted(set(_models)))}), "
            f"'p<i>' or a model.pt relative to {os.getcwd()})"
        )
    if not zipfile.is_zipfile(TRAVMAP_MODEL):  # torch.save writes a zip archive
        raise WorkflowError(
            f"config: key 'travmap.model': {TRAVMAP_MODEL} is not a model file (torch zip)"
        )
    # Its MLflow run id, for the record: a sweep point's metrics.json beside it, or the
    # selected.json beside a models/selected/ folder.
    TRAVMAP_RUN_INFO = [
        f
        for f in (
            os.path.join(
                os.path.dirname(os.path.abspath(TRAVMAP_MODEL)), "metrics.json"
            ),
            os.path.dirname(os.path.abspath(TRAVMAP_MODEL)) + ".json",
        )
        if os.path.isfile(f)
    ][:1]


# The ensemble (train.ensemble; rules/train.smk, ensemble_member): the maps' model's
# configuration retrained with the seed + k (ens<k>), so that its maps carry the spread;
# the selected model's when the maps use a model from elsewhere. That model is member 0.
ENS = [f"ens{k}" for k in range(1, config["train"]["ensemble"]["members"])]
if config["travmap"]["model"] in POINTS:
    ENS_BASE = config["travmap"]["model"]
    ENS_BASE_INFO = f"{R}/models/{ENS_BASE}/metrics.json"
else:
    ENS_BASE, ENS_BASE_INFO = "selected", f"{R}/models/selected.json"
# The maps' model is this study's (it can be retrained: ensemble, held-out model).
STUDY_MAPS_MODEL = (
    config["travmap"]["model"] == "selected" or config["travmap"]["model"] in POINTS
)
TRAVMAP_MEMBERS = [f"{R}/models/{e}/model.pt" for e in ENS] if STUDY_MAPS_MODEL else []


def travmap_geometry(wildcards):
    """The patch geometry the model must agree with: the training set's for this study's
    model (test_set checks every test map's patches against it, and a test map's own
    geometry.json is rewritten whenever its runs change, which would redraw the maps and
    rewalk the navigation for nothing); a test map's own patches for a model from
    elsewhere; none for an apply map and a model from elsewhere (it brings its geometry).
    """
    if STUDY_MAPS_MODEL:
        return [f"{R}/dataset/geometry.json"]
    if wildcards.map in ROLES["test"]:
        return [f"{R}/patches/{wildcards.map}/geometry.json"]
    return []


def travmap_map(wildcards):
    """The map's heights; an unknown map name stops the plan with a message naming it."""
    if wildcards.map not in MAPS:
        known = ", ".join(sorted(MAPS)[:12]) + (", ..." if len(MAPS) > 12 else "")
        raise WorkflowError(
            f"{R}/travmap/{wildcards.map}/: map '{wildcards.map}' is not defined in "
            f"{config['maps_dir']}/ (known: {known}); add a spec there (maps/README.md)"
        )
    return {
        "heights": f"{R}/terrain/{wildcards.map}.npy",
        "meta": f"{R}/terrain/{wildcards.map}.json",
        "nodata": f"{R}/terrain/{wildcards.map}.nodata.npy",  # unknown on the maps
    }


# Navigation (rules/plan.smk): the test maps planned on, the training maps the planner's
# parameters are chosen on, the methods, and the keys each rule depends on.
PLAN = config["plan"]
PLAN_MAPS = kdataset.match(ROLES["test"], PLAN["maps"])
PLAN_METHODS = PLAN["methods"]
# Map kinds whose threshold and success model come from the training maps (nav.tune).
TUNE_KINDS = sorted(
    {METHODS[m][0] for m in PLAN_METHODS} & {"network", "terrain"}
    if PLAN["min_success"] == "auto"
    else set()
)
TUNE_MAPS = kdataset.match(ROLES["train"], PLAN["tune"]["maps"]) if TUNE_KINDS else []
# plan.tune.holdout: the network's maps of the tuning maps by the maps' configuration
# trained without them (rule holdout_model), as new to it as the test maps are.
HOLDOUT = "network" in TUNE_KINDS and PLAN["tune"]["holdout"] and STUDY_MAPS_MODEL


def plan_maps():
    """The plan maps; none is an error only when planning is asked for (a study with other
    test maps than config.yaml's plan.maps still runs)."""
    if not PLAN_MAPS:
        raise WorkflowError(
            f"config: key 'plan.maps': {PLAN['maps']} match no test map (maps.test: "
            f"{ROLES['test']})"
        )
    if TUNE_KINDS and not TUNE_MAPS:
        raise WorkflowError(
            f"config: key 'plan.tune.maps': {PLAN['tune']['maps']} match no training map "
            "(plan.min_success 'auto' chooses the threshold on them)"
        )
    return PLAN_MAPS


# The maps drawn behind the paths, and the plan shown walking in the GIF.
PLAN_BACKGROUND = next(
    (
        k
        for k in ("network", "terrain", "truth")
        if k in {METHODS[m][0] for m in PLAN_METHODS}
    ),
    None,
)
PLAN_GIF_METHOD = next((m for m in PLAN_METHODS if m != "straight"), PLAN_METHODS[0])


def plan_cfg(keys, *sections, walks=False, **override):
    """Only the plan keys a rule uses (and whole sections), as one shell-quoted JSON
    argument: changing the time limit does not redraw the pairs. `walks`: the keys a
    simulated walk reads too (krocktrav.params: not the seed lists)."""
    plan = {k: PLAN[k] for k in keys} | override
    obj = {"plan": plan, **{s: config[s] for s in sections}}
    if walks:
        obj |= kparams.simulate(config, probe_map=False)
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
LATTICE_KEYS = [
    "step_m",
    "turn_radius_m",
    "tolerance_m",
    "clearance_m",
    "start_heading",
    "cost",
    "min_success",
]
NAV_KEYS = LATTICE_KEYS + list(TRIAL_KEYS)
# Tuning walks are open loop and walk every plan: no replan period, no threshold; of
# plan.tune only the cost variants (a tuning map added walks only that map).
TUNE_WALK_KEYS = [
    k for k in NAV_KEYS if k not in ("replan_s", "switch_margin", "min_success")
]
TUNE_VARIANTS = {k: PLAN["tune"][k] for k in ("failure_m", "heading_tolerance_deg")}


def pair_cfg(wildcards):
    """A tuning map's pairs are as many as plan.tune says."""
    if wildcards.map in TUNE_MAPS and wildcards.map not in PLAN_MAPS:
        return plan_cfg(PAIR_KEYS, pairs_per_map=PLAN["tune"]["pairs_per_map"])
    return plan_cfg(PAIR_KEYS)


def oriented_maps(method, map_name):
    """The oriented maps a method plans on: the network's traversability maps (rule
    travmap) or the ones the plan stage makes (terrain, truth)."""
    kind = METHODS[method][0]
    if kind is None:
        return {}
    base = (
        f"{R}/travmap/{map_name}"
        if kind == "network"
        else f"{R}/plan/{map_name}/{kind}_maps"
    )
    return maps_files(base)


def maps_files(base):
    """An oriented-maps folder's arrays and sidecar, as a job's inputs."""
    return {"maps": f"{base}/headings.npy", "maps_info": f"{base}/travmap.json"}


def tune_maps(kind, map_name):
    """The oriented maps a tuning walk plans on: for the network, the held-out model's."""
    if kind == "network" and HOLDOUT:
        return maps_files(f"{R}/plan/tune/{map_name}/holdout_maps")
    return oriented_maps(kind, map_name)


def method_inputs(method, map_name):
    """A test-map job's maps and, for a tuned kind, the parameters chosen on training maps."""
    out = oriented_maps(method, map_name)
    if METHODS[method][0] in TUNE_KINDS:
        out["tuning"] = f"{R}/plan/tuning/{METHODS[method][0]}.json"
    return out


PLAN_TARGETS = (
    [
        f"{R}/plan/summary.json",
        f"{R}/plan/summary.csv",
        f"{R}/plan/reliability.png",
        f"{R}/plan/walk.gif",
    ]
    + expand(f"{R}/plan/{{map}}/paths.png", map=PLAN_MAPS)
    if PLAN_BACKGROUND
    else [
        f"{R}/plan/summary.json",
        f"{R}/plan/summary.csv",
        f"{R}/plan/reliability.png",
    ]
)


# A tracking server (mlflow.tracking_uri http(s)://) is checked before the first job, not
# found missing by mlflow_init after every simulation (a dry run does not need it).
onstart:
    from krocktrav.learn import tracking as ktracking

    try:
        ktracking.check_server(
            config["mlflow"]["tracking_uri"] or "", config["mlflow"]["timeout_s"]
        )
    except KrockError as e:
        raise WorkflowError(f"config: {e}")
