"""Command line of the package: one subcommand per workflow step.

This module only parses arguments and calls the stage modules; each Snakemake rule
calls exactly one subcommand. Imports are lazy so that `krocktrav --help` is fast.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys


def _terrain(a):
    from krocktrav.world import terrain

    terrain.build(a.spec, a.height_scale, a.out, a.preview)


def _contact_sheet(a):
    from krocktrav.world import preview

    preview.contact_sheet(a.inputs, a.out)


def _render_robot(a):
    from krocktrav.sim import render

    render.render_walk(a.urdf, a.gait, a.seconds, a.out_dir, a.fps)


def _simulate(a):
    from krocktrav import config
    from krocktrav.sim import simulate

    cfg = config.load(a.config)
    simulate.run_job(cfg, a.map, a.heightmap, a.seed, a.out, a.spawn)


def _poses(a):
    from krocktrav.data import poses

    poses.mcap_to_parquet(a.mcap, a.out)


def _advancement(a):
    from krocktrav import config
    from krocktrav.data import advancement

    cfg = config.load(a.config)
    advancement.run(cfg, a.logs, a.heightmap, a.calibration, a.out, a.drops)


def _drops_summary(a):
    from krocktrav.data import advancement

    advancement.summarise_drops(a.drops, a.out)


def _trajectories(a):
    from krocktrav.data import trajectories

    trajectories.trajectories(a.heightmap, a.advancement, a.out, a.window_s)


def _calibrate(a):
    from krocktrav import config
    from krocktrav.data import calibration

    cfg = config.load(a.config)
    calibration.calibrate(cfg, a.logs, a.heightmap, a.out)


def _patches(a):
    from krocktrav import config
    from krocktrav.data import patches

    cfg = config.load(a.config)
    patches.run(cfg, a.heightmap, a.advancement, a.calibration, a.out_dir, a.drops)


def _dataset(a):
    from krocktrav import config
    from krocktrav.data import dataset

    cfg = config.load(a.config)
    dataset.build(cfg, a.train_maps, a.validation_maps, a.patches, a.out_dir)


def _test_set(a):
    from krocktrav.data import dataset

    dataset.build_test_set(a.patches, a.geometry, a.out)


def _dataset_card(a):
    from krocktrav import config
    from krocktrav.data import dataset

    cfg = config.load(a.config)
    dataset.card(cfg, a.splits, a.patches, a.out_dir)


def _mlflow_init(a):
    from krocktrav import config
    from krocktrav.learn import tracking

    cfg = config.load(a.config)
    tracking.init_study(cfg, a.train_maps, a.out)


def _train(a):
    import json

    from krocktrav.errors import KrockError
    from krocktrav.files import read_json
    from krocktrav.learn import train

    if (a.hp is None) == (a.selected is None):
        raise KrockError("give one of --hp and --selected")
    hp = json.loads(a.hp) if a.hp else read_json(a.selected)["hyperparameters"]
    train.run(
        hp,
        a.name,
        a.threads,
        a.device,
        a.train,
        a.validation,
        a.patches,
        a.geometry,
        a.study,
        a.out_dir,
        fraction=a.fraction,
        fraction_seed=a.fraction_seed,
        role="learning-curve" if a.selected else "sweep-point",
    )


def _select(a):
    from krocktrav.learn import selection

    selection.select(a.metrics, a.models, a.out, a.out_model, a.out_table, a.study)


def _evaluate(a):
    from krocktrav.learn import evaluate

    evaluate.run(
        threads=a.threads,
        device=a.device,
        selected_json=a.selected,
        model_files=a.models,
        test_parquet=a.test,
        patch_dir=a.patches,
        study_json=a.study,
        n_boot=a.bootstrap,
        threshold=a.threshold,
        out_json=a.out,
        out_predictions=a.predictions,
        out_bootstrap=a.bootstrap_out,
        out_figure=a.figure,
    )


def _evaluation_summary(a):
    from krocktrav.learn import summary

    summary.run(a.evaluations, a.bootstraps, a.selected, a.metrics, a.study, a.out_dir)


def _travmap(a):
    from krocktrav.errors import KrockError
    from krocktrav.use import travmap

    if (a.dem is None) == (a.heightmap is None):
        raise KrockError("give the heightmap or DEM once: as the argument or --heightmap")
    path = a.dem or a.heightmap
    out_dir = a.out_dir or travmap.default_out_dir(path)
    info = travmap.run(
        path,
        model_path=a.model,
        out_dir=out_dir,
        n_headings=a.headings,
        stride_px=a.stride_px,
        geometry_json=a.geometry,
        run_info_json=a.run_info,
        method=a.method,
        threads=a.threads,
        tile_px=a.tile_px,
    )
    out = os.path.join(out_dir, info["files"].get("geotiff") or info["files"]["min"])
    print(f"{info['map']}: {info['method']} map in {info['seconds']:.1f} s -> {out}")


def _ship_model(a):
    from krocktrav.learn import ship

    card = ship.ship(a.results, a.out_dir, a.point)
    t = card["test"]
    print(
        f"shipped {card['point']} ({card['model']}, {card['file_bytes']:,} bytes): test AUC "
        f"{t['auc_mean']} {t['auc_mean_95']} over {t['maps_in_mean']} maps -> {a.out_dir}"
    )


def _probe(a):
    from krocktrav import config
    from krocktrav.use import probe

    cfg = config.load(a.config)
    probe.run(cfg, a.heightmap, a.poses, a.calibration, a.model, a.out, a.figure)


def _probe_agreement(a):
    from krocktrav.use import probe

    probe.agreement(a.cells, a.out, a.table, a.figure)


def _explain(a):
    import torch

    from krocktrav import config
    from krocktrav.use import explain

    torch.set_num_threads(a.threads)
    cfg = config.load(a.config)
    explain.run(cfg, a.model, a.test, a.patches, a.out_dir, a.samples)


def _plan_pairs(a):
    from krocktrav import config
    from krocktrav.nav import bench

    bench.write_pairs(config.load(a.config), a.map, a.heightmap, a.out)


def _terrain_maps(a):
    from krocktrav import config
    from krocktrav.nav.terrain_cost import terrain_maps
    from krocktrav.use import oriented_maps
    from krocktrav.world.heightmap import Heightmap

    pc = config.load(a.config)["plan"]
    maps = terrain_maps(Heightmap.load(a.heightmap), pc["terrain"], pc["stride_px"], pc["headings"])
    oriented_maps.save(maps, a.out_dir, map=a.map, method="terrain", terrain=pc["terrain"])


def _truth_maps(a):
    from krocktrav import config
    from krocktrav.nav import truth_maps

    truth_maps.run(config.load(a.config), a.map, a.heightmap, a.calibration, a.out_dir)


def _plan(a):
    from krocktrav import config
    from krocktrav.nav import lattice

    lattice.run(
        config.load(a.config),
        map_name=a.map,
        method=a.method,
        out=a.out,
        pairs_path=a.pairs,
        maps_npy=a.maps,
        maps_sidecar=a.maps_info,
        start=a.start,
        goal=a.goal,
        tuning_path=a.tuning,
    )


def _navigate(a):
    from krocktrav import config
    from krocktrav.nav import navigate

    navigate.run(
        config.load(a.config),
        map_name=a.map,
        method=a.method,
        heightmap=a.heightmap,
        pairs_path=a.pairs,
        out_plans=a.out_plans,
        out_mcap=a.out_mcap,
        out_trials=a.out,
        maps_npy=a.maps,
        maps_info=a.maps_info,
        tuning_path=a.tuning,
        tune=a.tune,
    )


def _plan_tune(a):
    from krocktrav import config
    from krocktrav.nav import tune

    tune.run(config.load(a.config), a.trials, a.out, a.study)


def _plan_trials(a):
    from krocktrav import config
    from krocktrav.nav import walk

    walk.run_trials(config.load(a.config), a.heightmap, a.plans, a.out_mcap, a.out)


def _plan_summary(a):
    from krocktrav import config
    from krocktrav.nav import bench, figures

    pc = config.load(a.config)["plan"]
    bench.summarise(a.trials, a.out, a.csv, min_walks=pc["infeasible_walks"])
    figures.reliability_figure(a.out, a.reliability)
    if a.study:
        from krocktrav.nav import record

        params = {k: pc[k] for k in ("methods", "min_success", "replan_s", "pairs_per_map")}
        params["tuning"] = " ".join(a.tuning)
        record.log_to_study(a.out, a.study, params, [a.reliability])


def _plan_figure(a):
    from krocktrav.nav import figures

    figures.paths_figure(
        a.heightmap, a.maps, a.maps_info, a.plans, a.trials, a.out, trial_files=a.trial_json
    )


def _plan_gif(a):
    from krocktrav import config
    from krocktrav.nav import gif

    cfg = config.load(a.config)
    gif.render_trial(cfg, a.heightmap, a.plans, a.pair, a.out, a.maps, a.maps_info, a.tuning)


def _check_config(a):
    from krocktrav import config

    config.load(a.config)
    print(f"{a.config}: valid")


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="krocktrav", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    def cmd(name, func, help):
        s = sub.add_parser(name, help=help)
        s.set_defaults(func=func)
        return s

    s = cmd("check-config", _check_config, "validate a config against the schema")
    s.add_argument("--config", required=True)

    s = cmd("terrain", _terrain, "generate one map from its spec")
    s.add_argument("--spec", required=True)
    s.add_argument("--height-scale", type=float, default=1.0)
    s.add_argument("--out", required=True, help="heights .npy (a .json sidecar is written beside)")
    s.add_argument("--preview", required=True, help="hillshade PNG")

    s = cmd("contact-sheet", _contact_sheet, "one picture of all maps")
    s.add_argument("--inputs", nargs="+", required=True, help="heights .npy files")
    s.add_argument("--out", required=True)

    s = cmd("render-robot", _render_robot, "render Krock walking to PNG frames and a GIF")
    s.add_argument("--urdf", default="robots/krock/krock.urdf")
    s.add_argument("--gait", default="normal")
    s.add_argument("--seconds", type=float, default=4.0)
    s.add_argument("--fps", type=float, default=10.0)
    s.add_argument("--out-dir", required=True)

    s = cmd("simulate", _simulate, "run the episodes of one (map, seed) job to MCAP")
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

    s = cmd("poses", _poses, "convert one simulation MCAP to a pose table (Parquet)")
    s.add_argument("--mcap", required=True)
    s.add_argument("--out", required=True)

    s = cmd("advancement", _advancement, "clean a log and compute advancement")
    s.add_argument("--config", required=True)
    s.add_argument("--logs", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--calibration", required=True, help="calibration.json (steady start)")
    s.add_argument("--out", required=True)
    s.add_argument("--drops", required=True, help="JSON of dropped rows by reason")

    s = cmd("drops-summary", _drops_summary, "one table of rows dropped per run and reason")
    s.add_argument("--drops", nargs="+", required=True, help=".drops.json files")
    s.add_argument("--out", required=True, help="CSV")

    s = cmd("trajectories", _trajectories, "paths over a map coloured by advancement")
    s.add_argument("--heightmap", required=True)
    s.add_argument("--advancement", nargs="+", required=True)
    s.add_argument("--window-s", type=float, default=None)
    s.add_argument("--out", required=True)

    s = cmd("calibrate", _calibrate, "flat-ground advancement per window")
    s.add_argument("--config", required=True)
    s.add_argument("--logs", nargs="+", required=True)
    s.add_argument("--heightmap", required=True, help="the flat map's heights .npy")
    s.add_argument("--out", required=True)

    s = cmd("patches", _patches, "cut labelled oriented patches of one map")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--advancement", nargs="+", required=True)
    s.add_argument("--drops", nargs="+", required=True, help="their .drops.json files")
    s.add_argument("--calibration", required=True)
    s.add_argument("--out-dir", required=True)

    s = cmd("dataset", _dataset, "assemble the train and validation sets")
    s.add_argument("--config", required=True)
    s.add_argument("--train-maps", nargs="+", required=True)
    s.add_argument("--validation-maps", nargs="*", default=[])
    s.add_argument("--patches", nargs="+", required=True, help="patch folders, one per map")
    s.add_argument("--out-dir", required=True)

    s = cmd("test-set", _test_set, "the test set of one held-out map")
    s.add_argument("--patches", required=True, help="the map's patch folder")
    s.add_argument("--geometry", required=True, help="the training set's geometry.json")
    s.add_argument("--out", required=True, help="test_<map>.parquet")

    s = cmd("dataset-card", _dataset_card, "the dataset card: tables, histograms, gallery")
    s.add_argument("--config", required=True)
    s.add_argument("--splits", nargs="+", required=True, help="split tables (.parquet)")
    s.add_argument("--patches", nargs="+", required=True, help="patch folders, one per map")
    s.add_argument("--out-dir", required=True)

    s = cmd("mlflow-init", _mlflow_init, "create the MLflow store, experiment and study run")
    s.add_argument("--config", required=True)
    s.add_argument("--train-maps", nargs="+", required=True, help="the study's training maps")
    s.add_argument("--out", required=True)

    s = cmd("train", _train, "train one model (a sweep point or a learning-curve model)")
    s.add_argument("--hp", help="JSON of the point's hyperparameters")
    s.add_argument("--selected", help="selected.json: train its hyperparameters instead")
    s.add_argument("--name", required=True, help="the model's name: p<i> or lc<percent>")
    s.add_argument("--fraction", type=float, default=1.0, help="share of training runs kept")
    s.add_argument("--fraction-seed", type=int, default=0, help="seeds which runs are kept")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    s.add_argument("--train", required=True, help="train.parquet")
    s.add_argument("--validation", required=True, help="validation.parquet")
    s.add_argument("--patches", nargs="+", required=True, help="patch folders of their maps")
    s.add_argument("--geometry", required=True, help="the training set's geometry.json")
    s.add_argument("--study", required=True)
    s.add_argument("--out-dir", required=True)

    s = cmd("select", _select, "choose the sweep point by validation AUC")
    s.add_argument("--metrics", nargs="+", required=True, help="metrics.json of each point")
    s.add_argument("--models", nargs="+", required=True, help="model.pt of each point, in order")
    s.add_argument("--study", help="study.json: register the selected model in MLflow")
    s.add_argument("--out", required=True, help="selected.json")
    s.add_argument("--out-model", required=True, help="where the chosen model is copied")
    s.add_argument("--out-table", required=True, help="sweep.csv: every point's validation")

    s = cmd("evaluate", _evaluate, "evaluate every model of the study on one test map")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    s.add_argument("--selected", required=True, help="selected.json")
    s.add_argument("--models", nargs="+", required=True, help="model files (models/<name>/)")
    s.add_argument("--test", required=True, help="test_<map>.parquet")
    s.add_argument("--patches", required=True, help="the map's patch folder")
    s.add_argument("--study", required=True)
    s.add_argument("--bootstrap", type=int, default=1000, help="resamples of runs")
    s.add_argument("--threshold", type=float, default=0.5)
    s.add_argument("--out", required=True, help="<map>.json")
    s.add_argument("--predictions", required=True, help="<map>.predictions.parquet")
    s.add_argument("--bootstrap-out", required=True, help="<map>.bootstrap.parquet")
    s.add_argument("--figure", required=True, help="<map>.png: ROC, PR, reliability")

    s = cmd("evaluation-summary", _evaluation_summary, "tables over a set of test maps")
    s.add_argument("--evaluations", nargs="+", required=True, help="<map>.json files")
    s.add_argument("--bootstraps", nargs="+", required=True, help="<map>.bootstrap.parquet")
    s.add_argument("--metrics", nargs="+", required=True, help="models/<name>/metrics.json")
    s.add_argument("--selected", required=True)
    s.add_argument("--study", required=True)
    s.add_argument("--out-dir", required=True, help="the evaluation folder")

    s = cmd("travmap", _travmap, "oriented traversability maps of a heightmap by a model")
    s.add_argument("dem", nargs="?", help="a GeoTIFF DEM (.tif) or terrain/<map>.npy")
    s.add_argument("--heightmap", help="terrain/<map>.npy (with its .json) or a GeoTIFF DEM")
    s.add_argument("--model", help="a model file (model.pt); default: the shipped one-pass net")
    s.add_argument("--out-dir", help="folder for the maps and pictures (default <name>_travmap)")
    s.add_argument("--headings", type=int, help="number of headings (default: the config's)")
    s.add_argument("--stride-px", type=int, help="grid step in map samples (the config's)")
    s.add_argument("--geometry", help="patch geometry.json the model must agree with")
    s.add_argument("--run-info", help="selected.json or metrics.json: the model's run id")
    s.add_argument("--method", choices=["auto", "one-pass", "patches"], default="auto")
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--tile-px", type=int, default=2000, help="map samples per tile side")

    s = cmd(
        "ship-model", _ship_model, "copy a study's one-pass model into the package, with its card"
    )
    s.add_argument("--results", required=True, help="a finished study's results folder")
    s.add_argument("--point", help="the sweep point (default: the one-pass network's)")
    s.add_argument("--out-dir", default="workflow/krocktrav/models", help="package models folder")

    s = cmd("probe", _probe, "network against simulator on the cells of one probe map")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True, help="the probe map's heights .npy")
    s.add_argument("--poses", nargs="+", required=True, help="its pose tables, one per seed")
    s.add_argument("--calibration", required=True)
    s.add_argument("--model", required=True, help="the selected model file")
    s.add_argument("--out", required=True, help="per-cell table (.parquet)")
    s.add_argument("--figure", required=True, help="heat maps PNG")

    s = cmd("probe-agreement", _probe_agreement, "agreement over every probe cell")
    s.add_argument("--cells", nargs="+", required=True, help="per-cell tables of the probe maps")
    s.add_argument("--out", required=True, help="agreement.json")
    s.add_argument("--table", required=True, help="the disagreeing cells (.csv)")
    s.add_argument("--figure", required=True, help="agreement PNG")

    s = cmd("explain", _explain, "Grad-CAM galleries of the selected model on the test maps")
    s.add_argument("--config", required=True)
    s.add_argument("--threads", type=int, default=2)
    s.add_argument("--model", required=True, help="the selected model file")
    s.add_argument("--test", nargs="+", required=True, help="test_<map>.parquet files")
    s.add_argument("--patches", nargs="+", required=True, help="their maps' patch folders")
    s.add_argument("--out-dir", required=True, help="folder of the gallery PNGs")
    s.add_argument("--samples", required=True, help="the samples shown (.parquet)")

    s = cmd("plan-pairs", _plan_pairs, "seeded start/goal pairs of one map (planning benchmark)")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--out", required=True, help="pairs.json")

    s = cmd("terrain-maps", _terrain_maps, "terrain-only oriented maps (slope, step) of a map")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--out-dir", required=True)

    s = cmd("truth-maps", _truth_maps, "oriented maps measured in the simulator (costly)")
    s.add_argument("--config", required=True)
    s.add_argument("--map", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--calibration", required=True, help="calibration.json (label threshold)")
    s.add_argument("--out-dir", required=True)

    s = cmd("plan", _plan, "plan paths on oriented traversability maps")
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

    s = cmd("navigate", _navigate, "plan a map's pairs with one method and walk the plans")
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

    s = cmd("plan-tune", _plan_tune, "choose the planner's parameters on training-map walks")
    s.add_argument("--config", required=True)
    s.add_argument("--trials", nargs="+", required=True, help="tuning trials.json files")
    s.add_argument("--out", required=True, help="tuning/<kind>.json")
    s.add_argument("--study", help="study.json: log the sweep to a child run of it")

    s = cmd("plan-trials", _plan_trials, "walk planned paths in PyBullet, log to MCAP")
    s.add_argument("--config", required=True)
    s.add_argument("--heightmap", required=True)
    s.add_argument("--plans", required=True, help="plans.json")
    s.add_argument("--out-mcap", required=True)
    s.add_argument("--out", required=True, help="trials.json")

    s = cmd("plan-summary", _plan_summary, "feasibility, success, refusals, SPL, calibration")
    s.add_argument("--config", required=True)
    s.add_argument("--trials", nargs="+", required=True, help="trials.json files")
    s.add_argument("--out", required=True, help="summary.json")
    s.add_argument("--csv", required=True, help="summary.csv")
    s.add_argument("--reliability", required=True, help="reliability diagram PNG")
    s.add_argument("--tuning", nargs="*", default=[], help="tuning/<kind>.json the plans used")
    s.add_argument("--study", help="study.json: log the benchmark to a child run of it")

    s = cmd("plan-figure", _plan_figure, "planned and walked paths over the minimum map")
    s.add_argument("--heightmap", required=True)
    s.add_argument("--maps", required=True, help="background oriented maps headings.npy")
    s.add_argument("--maps-info", required=True)
    s.add_argument("--plans", nargs="+", required=True, help="plans.json of each method")
    s.add_argument("--trials", nargs="*", default=[], help="trials.mcap of each method")
    s.add_argument("--trial-json", nargs="*", default=[], help="trials.json of each method")
    s.add_argument("--out", required=True, help="PNG")

    s = cmd("plan-gif", _plan_gif, "animated GIF of one planned walk (TinyRenderer)")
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
