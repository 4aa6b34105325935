"""Command line of the package: one subcommand per workflow step.

This module only parses arguments and calls the command's handler (commands.py), which
calls the stage modules; each Snakemake rule calls exactly one subcommand. Imports are
lazy so that `krocktrav --help` is fast.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

# Each command is one workflow job on one core (torch's threads come from --threads).
# OpenBLAS, loaded with numpy, otherwise starts a thread per core at import: ~0.1 CPU-s
# of every job's start-up (480 jobs in the default study), spent before any work and
# again spinning between calls. A user's own setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from krocktrav import commands  # noqa: E402


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="krocktrav", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def cmd(name, func, help):
        s = sub.add_parser(name, help=help)
        s.set_defaults(func=func)
        return s

    s = cmd("check-config", commands.check_config, "validate a config against the schema")
    s.add_argument("--config", required=True)

    s = cmd("terrain", commands.terrain, "generate one map from its spec")
    s.add_argument("--spec", required=True)
    s.add_argument("--height-scale", type=float, default=1.0)
    s.add_argument("--out", required=True, help="heights .npy (a .json sidecar is written beside)")
    s.add_argument("--preview", required=True, help="hillshade PNG")

    s = cmd("contact-sheet", commands.contact_sheet, "one picture of all maps")
    s.add_argument("--inputs", nargs="+", required=True, help="heights .npy files")
    s.add_argument("--out", required=True)

    s = cmd("render-robot", commands.render_robot, "render Krock walking to PNG frames and a GIF")
    s.add_argument("--urdf", default="robots/krock/krock.urdf")
    s.add_argument("--config", required=True, help="JSON or YAML: robot.gait")
    s.add_argument("--seconds", type=float, default=4.0)
    s.add_argument("--fps", type=float, default=10.0)
    s.add_argument("--out-dir", required=True)

    s = cmd("simulate", commands.simulate, "run the episodes of one (map, seed) job to MCAP")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--seed", type=int, required=True)
    s.add_argument("--out", required=True)
    s.add_argument(
        "--spawn",
        choices=["random", "flat"],
        default=None,
        help="the map's spawn strategy (its spec's spawn field; default simulation.spawn)",
    )
    s.add_argument(
        "--acquisition",
        help="a second round's job (second_round): a first-round model's traversability-map "
        "folder of this map; spawns go where it is uncertain",
    )

    s = cmd("poses", commands.poses, "convert one simulation MCAP to a pose table (Parquet)")
    s.add_argument("--mcap", required=True)
    s.add_argument("--out", required=True)

    s = cmd("advancement", commands.advancement, "clean a log and compute advancement")
    s.add_argument("--config", required=True)
    s.add_argument("--logs", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--calibration", required=True, help="calibration.json (steady start)")
    s.add_argument("--out", required=True)
    s.add_argument("--drops", required=True, help="JSON of dropped rows by reason")

    s = cmd("drops-summary", commands.drops_summary, "one table of rows dropped per run and reason")
    s.add_argument("--drops", nargs="+", required=True, help=".drops.json files")
    s.add_argument("--out", required=True, help="CSV")

    s = cmd("trajectories", commands.trajectories, "paths over maps coloured by advancement")
    s.add_argument("--maps", nargs="+", required=True, help="map names")
    s.add_argument("--heightmap", nargs="+", required=True, help="one per map, in order")
    s.add_argument(
        "--advancement", nargs="+", required=True, help="tables (their `map` column says whose)"
    )
    s.add_argument("--config", required=True, help="JSON or YAML: advancement.window_s")
    s.add_argument("--out", nargs="+", required=True, help="one PNG per map, in order")

    s = cmd("calibrate", commands.calibrate, "flat-ground advancement per window")
    s.add_argument("--config", required=True)
    s.add_argument("--logs", nargs="+", required=True)
    s.add_argument("--heightmap", required=True, help="the flat map's heights .npy")
    s.add_argument("--out", required=True)

    s = cmd("patches", commands.patches, "cut labelled oriented patches of one map")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--advancement", nargs="+", required=True)
    s.add_argument("--drops", nargs="+", required=True, help="their .drops.json files")
    s.add_argument("--calibration", required=True)
    s.add_argument("--footprint", help="footprint.json: the body's reach on terrain")
    s.add_argument("--out-dir", required=True)

    s = cmd("footprint", commands.footprint, "measure the body's reach on the training maps")
    s.add_argument("--config", required=True)
    s.add_argument("--poses", nargs="+", required=True, help="pose tables <map>/seed<k>.parquet")
    s.add_argument("--advancement", nargs="+", required=True, help="their advancement tables")
    s.add_argument("--out", required=True, help="footprint.json")

    s = cmd("dataset", commands.dataset, "assemble the train and validation sets")
    s.add_argument("--config", required=True)
    s.add_argument("--train-maps", nargs="+", required=True)
    s.add_argument("--validation-maps", nargs="*", default=[])
    s.add_argument("--patches", nargs="+", required=True, help="patch folders, one per map")
    s.add_argument("--out-dir", required=True)

    s = cmd("test-set", commands.test_set, "the test set of one held-out map")
    s.add_argument("--patches", required=True, help="the map's patch folder")
    s.add_argument("--geometry", required=True, help="the training set's geometry.json")
    s.add_argument("--out", required=True, help="test_<map>.parquet")

    s = cmd("dataset-card", commands.dataset_card, "the dataset card: tables, histograms, gallery")
    s.add_argument("--config", required=True)
    s.add_argument("--splits", nargs="+", required=True, help="split tables (.parquet)")
    s.add_argument("--patches", nargs="+", required=True, help="patch folders, one per map")
    s.add_argument("--out-dir", required=True)

    s = cmd(
        "mlflow-init", commands.mlflow_init, "create the MLflow store, experiment and study run"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--train-maps", nargs="+", required=True, help="the study's training maps")
    s.add_argument("--out", required=True)

    s = cmd(
        "train",
        commands.train,
        "train one model (a sweep point, a learning-curve model or an ensemble member)",
    )
    s.add_argument("--hp", help="JSON of the point's hyperparameters")
    s.add_argument("--selected", help="selected.json: train its hyperparameters instead")
    s.add_argument("--name", required=True, help="the model's name: p<i>, lc<percent> or ens<k>")
    s.add_argument("--fraction", type=float, default=1.0, help="share of training runs kept")
    s.add_argument(
        "--member",
        type=int,
        default=0,
        help="with --selected: ensemble member k, trained with the seed + k",
    )
    s.add_argument(
        "--exclude-maps",
        nargs="+",
        default=[],
        metavar="MAP",
        help="leave every sample of these maps out (the planner's held-out model, nav.tune)",
    )
    s.add_argument(
        "--config", required=True, help="JSON or YAML: train.device, train.learning_curve.seed"
    )
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--train", required=True, help="train.parquet")
    s.add_argument("--validation", required=True, help="validation.parquet")
    s.add_argument("--patches", nargs="+", required=True, help="patch folders of their maps")
    s.add_argument("--geometry", required=True, help="the training set's geometry.json")
    s.add_argument("--study", required=True)
    s.add_argument("--out-dir", required=True)

    s = cmd("select", commands.select, "choose the sweep point by validation AUC")
    s.add_argument("--metrics", nargs="+", required=True, help="metrics.json of each point")
    s.add_argument("--models", nargs="+", required=True, help="model.pt of each point, in order")
    s.add_argument("--study", help="study.json: register the selected model in MLflow")
    s.add_argument("--out", required=True, help="selected.json")
    s.add_argument("--out-model", required=True, help="where the chosen model is copied")
    s.add_argument("--out-table", required=True, help="sweep.csv: every point's validation")

    s = cmd("evaluate", commands.evaluate, "evaluate every model of the study on one test map")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument(
        "--config",
        required=True,
        help="JSON or YAML: train.device, evaluation.bootstrap, evaluation.threshold",
    )
    s.add_argument("--selected", required=True, help="selected.json")
    s.add_argument("--models", nargs="+", required=True, help="model files (models/<name>/)")
    s.add_argument("--test", required=True, help="test_<map>.parquet")
    s.add_argument("--patches", required=True, help="the map's patch folder")
    s.add_argument("--study", required=True)
    s.add_argument("--out", required=True, help="<map>.json")
    s.add_argument("--predictions", required=True, help="<map>.predictions.parquet")
    s.add_argument("--bootstrap-out", required=True, help="<map>.bootstrap.parquet")
    s.add_argument("--figure", required=True, help="<map>.png: ROC, PR, reliability")
    s.add_argument(
        "--ensemble-base",
        default="selected",
        help="member 0 of the ensemble with the ens<k> models: a point p<i> or 'selected'",
    )

    s = cmd("evaluation-summary", commands.evaluation_summary, "tables over a set of test maps")
    s.add_argument("--evaluations", nargs="+", required=True, help="<map>.json files")
    s.add_argument("--bootstraps", nargs="+", required=True, help="<map>.bootstrap.parquet")
    s.add_argument("--metrics", nargs="+", required=True, help="models/<name>/metrics.json")
    s.add_argument("--selected", required=True)
    s.add_argument("--study", required=True)
    s.add_argument("--out-dir", required=True, help="the evaluation folder")

    s = cmd(
        "size-test-sets",
        commands.size_test_sets,
        "write the overlay whose test seeds narrow each test map's AUC interval to a width",
    )
    s.add_argument("--summary", required=True, help="a study's evaluation/summary.csv")
    s.add_argument("--config", nargs="+", required=True, help="the config files the study ran with")
    s.add_argument("--half-width", type=float, default=0.03, help="target (default 0.03)")
    s.add_argument("--margin", type=float, default=1.0, help="runs x this (at least 1)")
    s.add_argument("--out", required=True, help="the overlay (YAML) to write")

    s = cmd("travmap", commands.travmap, "oriented traversability maps of a heightmap by a model")
    s.add_argument("dem", nargs="?", help="a GeoTIFF DEM (.tif) or terrain/<map>.npy")
    s.add_argument("--heightmap", help="terrain/<map>.npy (with its .json) or a GeoTIFF DEM")
    s.add_argument("--model", help="a model file (model.pt); default: the shipped one-pass net")
    s.add_argument("--out-dir", help="folder for the maps and pictures (default <name>_travmap)")
    s.add_argument("--config", help="JSON or YAML: travmap.headings, travmap.stride_px")
    s.add_argument("--headings", type=int, help="number of headings (default: the config's)")
    s.add_argument("--stride-px", type=int, help="grid step in map samples (the config's)")
    s.add_argument("--geometry", help="patch geometry.json the model must agree with")
    s.add_argument("--run-info", help="selected.json or metrics.json: the model's run id")
    s.add_argument("--method", choices=["auto", "one-pass", "patches"], default="auto")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--tile-px", type=int, default=2000, help="map samples per tile side")
    s.add_argument(
        "--member",
        action="append",
        default=[],
        help="the same network on another seed (model.pt; repeat it): write the ensemble's spread",
    )

    s = cmd(
        "ship-model",
        commands.ship_model,
        "copy a study's one-pass model into the package, with its card",
    )
    s.add_argument("--results", required=True, help="a finished study's results folder")
    s.add_argument("--point", help="the sweep point (default: the one-pass network's)")
    s.add_argument("--out-dir", default="workflow/krocktrav/models", help="package models folder")

    s = cmd("probe", commands.probe, "network against simulator on the cells of one probe map")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True, help="the probe map's heights .npy")
    s.add_argument("--poses", nargs="+", required=True, help="its pose tables, one per seed")
    s.add_argument("--calibration", required=True)
    s.add_argument("--model", required=True, help="the selected model file")
    s.add_argument("--out", required=True, help="per-cell table (.parquet)")
    s.add_argument("--figure", required=True, help="heat maps PNG")

    s = cmd("probe-agreement", commands.probe_agreement, "agreement over every probe cell")
    s.add_argument("--cells", nargs="+", required=True, help="per-cell tables of the probe maps")
    s.add_argument("--out", required=True, help="agreement.json")
    s.add_argument("--table", required=True, help="the disagreeing cells (.csv)")
    s.add_argument("--figure", required=True, help="agreement PNG")

    s = cmd(
        "explain", commands.explain, "Grad-CAM galleries of the selected model on the test maps"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--model", required=True, help="the selected model file")
    s.add_argument("--test", nargs="+", required=True, help="test_<map>.parquet files")
    s.add_argument("--patches", nargs="+", required=True, help="their maps' patch folders")
    s.add_argument("--out-dir", required=True, help="folder of the gallery PNGs")
    s.add_argument("--samples", required=True, help="the samples shown (.parquet)")

    s = cmd(
        "plan-pairs", commands.plan_pairs, "seeded start/goal pairs of one map (planning benchmark)"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--out", required=True, help="pairs.json")

    s = cmd(
        "terrain-maps", commands.terrain_maps, "terrain-only oriented maps (slope, step) of a map"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--out-dir", required=True)

    s = cmd("truth-maps", commands.truth_maps, "oriented maps measured in the simulator (costly)")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--calibration", required=True, help="calibration.json (label threshold)")
    s.add_argument("--out-dir", required=True)

    s = cmd("oracle", commands.oracle, "re-simulate a test map's sampled poses (the ceiling)")
    s.add_argument("--config", required=True, help="JSON or YAML: oracle, simulation, ...")
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--test", required=True, help="test_<map>.parquet: the poses")
    s.add_argument("--calibration", required=True, help="calibration.json (label threshold)")
    s.add_argument("--spawn", help="the map's spawn strategy (default: simulation.spawn)")
    s.add_argument("--out", required=True, help="oracle/<map>.parquet")

    s = cmd("oracle-summary", commands.oracle_summary, "the network against the oracle")
    s.add_argument("--config", required=True, help="JSON or YAML: evaluation.bootstrap")
    s.add_argument("--oracle", nargs="+", required=True, help="oracle/<map>.parquet files")
    s.add_argument("--predictions", nargs="+", required=True, help="one per map, in order")
    s.add_argument("--selected", required=True, help="selected.json")
    s.add_argument("--study", help="study.json: log a run to MLflow")
    s.add_argument("--out-dir", required=True, help="the oracle folder")

    s = cmd("plan", commands.plan, "plan paths on oriented traversability maps")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True, help="the map's name (recorded in the output)")
    s.add_argument("--method", required=True, help="a plan.methods entry (nav.navigate)")
    s.add_argument("--pairs", help="pairs.json (else --start and --goal)")
    s.add_argument("--tuning", help="plan/tuning.json: cost, success model, threshold")
    s.add_argument("--start", type=float, nargs=3, metavar=("X", "Y", "YAW"))
    s.add_argument("--goal", type=float, nargs=2, metavar=("X", "Y"))
    s.add_argument("--maps", help="oriented maps headings.npy (not for straight)")
    s.add_argument("--maps-info", help="their JSON sidecar (travmap.json)")
    s.add_argument("--out", required=True, help="plans.json")

    s = cmd("navigate", commands.navigate, "plan a map's pairs with one method and walk the plans")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--method", required=True, help="a plan.methods entry (nav.navigate)")
    s.add_argument("--heightmap", required=True)
    s.add_argument("--pairs", required=True, help="pairs.json")
    s.add_argument("--maps", help="oriented maps headings.npy (not for straight)")
    s.add_argument("--maps-info", help="their JSON sidecar (travmap.json)")
    s.add_argument("--tuning", help="plan/tuning.json (the parameters chosen on training maps)")
    s.add_argument("--tune", action="store_true", help="a tuning job: every cost variant")
    s.add_argument("--out-plans", required=True, help="plans.json")
    s.add_argument("--out-mcap", required=True, help="trials.mcap")
    s.add_argument("--out", required=True, help="trials.json")

    s = cmd(
        "plan-tune", commands.plan_tune, "choose the planner's parameters on training-map walks"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--trials", nargs="+", required=True, help="tuning trials.json files")
    s.add_argument("--out", required=True, help="tuning/<kind>.json")
    s.add_argument("--study", help="study.json: log the sweep to a child run of it")

    s = cmd("plan-trials", commands.plan_trials, "walk planned paths in PyBullet, log to MCAP")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--plans", required=True, help="plans.json")
    s.add_argument("--out-mcap", required=True)
    s.add_argument("--out", required=True, help="trials.json")

    s = cmd(
        "plan-summary", commands.plan_summary, "feasibility, success, refusals, SPL, calibration"
    )
    s.add_argument("--config", required=True)
    s.add_argument("--trials", nargs="+", required=True, help="trials.json files")
    s.add_argument("--out", required=True, help="summary.json")
    s.add_argument("--csv", required=True, help="summary.csv")
    s.add_argument("--reliability", required=True, help="reliability diagram PNG")
    s.add_argument("--tuning", nargs="*", default=[], help="tuning/<kind>.json the plans used")
    s.add_argument("--study", help="study.json: log the benchmark to a child run of it")

    s = cmd("plan-figure", commands.plan_figure, "planned and walked paths over the minimum map")
    s.add_argument("--heightmap", required=True)
    s.add_argument("--maps", required=True, help="background oriented maps headings.npy")
    s.add_argument("--maps-info", required=True)
    s.add_argument("--plans", nargs="+", required=True, help="plans.json of each method")
    s.add_argument("--trials", nargs="*", default=[], help="trials.mcap of each method")
    s.add_argument("--trial-json", nargs="*", default=[], help="trials.json of each method")
    s.add_argument("--out", required=True, help="PNG")

    s = cmd("plan-gif", commands.plan_gif, "animated GIF of one planned walk (TinyRenderer)")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--plans", required=True)
    s.add_argument("--pair", type=int, default=0)
    s.add_argument("--maps", help="the method's oriented maps (closed loop: it replans)")
    s.add_argument("--maps-info")
    s.add_argument("--tuning", help="plan/tuning.json")
    s.add_argument("--out", required=True, help="GIF")
    return p


def main(argv: list[str] | None = None) -> None:
    args = parser().parse_args(argv)
    # Progress goes to stderr, which every rule sends to its log file.
    logging.basicConfig(
        level=os.environ.get("KROCKTRAV_LOG_LEVEL", "INFO"),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    from krocktrav.errors import KrockError

    try:
        args.func(args)
    except KrockError as e:
        # Bad input: one clear line naming the file, key or value; no traceback. Anything
        # else is a bug and keeps its traceback.
        print(f"krocktrav {args.command}: error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
