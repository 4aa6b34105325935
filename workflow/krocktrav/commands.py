"""What each CLI subcommand does: one handler per command, called with its parsed
arguments by `krocktrav.cli.main` (cli.py holds the parser).

A handler only loads the inputs the stage needs (e.g. the config) and calls one stage
module. Every import is inside its handler, so that `krocktrav --help` stays fast and
`krocktrav.deps` reads each command's modules from its handler alone.
"""

from __future__ import annotations

import os


def terrain(a):
    from krocktrav.world import terrain

    terrain.build(a.spec, a.height_scale, a.out, a.preview)


def contact_sheet(a):
    from krocktrav.world import preview

    preview.contact_sheet(a.inputs, a.out)


def render_robot(a):
    from krocktrav import config
    from krocktrav.sim import render

    gait = config.load(a.config)["robot"]["gait"]
    render.render_walk(a.urdf, gait, a.seconds, a.out_dir, a.fps)


def simulate(a):
    from krocktrav import config
    from krocktrav.sim import simulate

    cfg = config.load(a.config)
    simulate.run_job(cfg, a.map, a.heightmap, a.seed, a.out, a.spawn, a.acquisition)


def poses(a):
    from krocktrav.data import poses

    poses.mcap_to_parquet(a.mcap, a.out)


def advancement(a):
    from krocktrav import config
    from krocktrav.data import advancement

    cfg = config.load(a.config)
    advancement.run(cfg, a.logs, a.heightmap, a.calibration, a.out, a.drops)


def drops_summary(a):
    from krocktrav.data import advancement

    advancement.summarise_drops(a.drops, a.out)


def trajectories(a):
    from krocktrav import config
    from krocktrav.data import trajectories

    window_s = config.load(a.config)["advancement"]["window_s"]
    trajectories.draw_maps(a.maps, a.heightmap, a.advancement, a.out, window_s)


def calibrate(a):
    from krocktrav import config
    from krocktrav.data import calibration

    cfg = config.load(a.config)
    calibration.calibrate(cfg, a.logs, a.heightmap, a.out)


def patches(a):
    from krocktrav import config
    from krocktrav.data import patches

    cfg = config.load(a.config)
    patches.run(cfg, a.heightmap, a.advancement, a.calibration, a.out_dir, a.drops, a.footprint)


def footprint(a):
    from krocktrav import config
    from krocktrav.data import footprint

    footprint.run(config.load(a.config), a.poses, a.advancement, a.out)


def dataset(a):
    from krocktrav import config
    from krocktrav.data import dataset

    cfg = config.load(a.config)
    dataset.build(cfg, a.train_maps, a.validation_maps, a.patches, a.out_dir)


def test_set(a):
    from krocktrav.data import dataset

    dataset.build_test_set(a.patches, a.geometry, a.out)


def dataset_card(a):
    from krocktrav import config
    from krocktrav.data import dataset_card

    cfg = config.load(a.config)
    dataset_card.card(cfg, a.splits, a.patches, a.out_dir)


def mlflow_init(a):
    from krocktrav import config
    from krocktrav.learn import tracking

    cfg = config.load(a.config)
    tracking.init_study(cfg, a.train_maps, a.out)


def train(a):
    import json

    from krocktrav import config
    from krocktrav.errors import KrockError
    from krocktrav.files import read_json
    from krocktrav.learn import train

    if (a.hp is None) == (a.selected is None):
        raise KrockError("give one of --hp and --selected")
    hp = json.loads(a.hp) if a.hp else read_json(a.selected)["hyperparameters"]
    if a.member:
        if a.hp is not None or a.fraction < 1.0:
            raise KrockError("--member k retrains the --selected configuration on every run")
        hp = {**hp, "seed": (hp["seed"] + a.member) % 2**32}
    if a.exclude_maps and (a.member or a.fraction < 1.0):
        raise KrockError("--exclude-maps trains the configuration on every run of the others")
    role = (
        "held-out"
        if a.exclude_maps
        else "ensemble-member"
        if a.member
        else "learning-curve"
        if a.selected
        else "sweep-point"
    )
    cfg = config.load(a.config)["train"]
    train.run(
        hp,
        a.name,
        a.threads,
        cfg["device"],
        a.train,
        a.validation,
        a.patches,
        a.geometry,
        a.study,
        a.out_dir,
        fraction=a.fraction,
        fraction_seed=cfg["learning_curve"]["seed"],  # used where fraction < 1 only
        role=role,
        exclude_maps=a.exclude_maps,
    )


def select(a):
    from krocktrav.learn import selection

    selection.select(a.metrics, a.models, a.out, a.out_model, a.out_table, a.study)


def evaluate(a):
    from krocktrav import config
    from krocktrav.learn import evaluate

    cfg = config.load(a.config)
    evaluate.run(
        threads=a.threads,
        device=cfg["train"]["device"],
        selected_json=a.selected,
        model_files=a.models,
        test_parquet=a.test,
        patch_dir=a.patches,
        study_json=a.study,
        n_boot=cfg["evaluation"]["bootstrap"],
        threshold=cfg["evaluation"]["threshold"],
        out_json=a.out,
        out_predictions=a.predictions,
        out_bootstrap=a.bootstrap_out,
        out_figure=a.figure,
        ensemble_base=a.ensemble_base,
    )


def evaluation_summary(a):
    from krocktrav.learn import summary

    summary.run(a.evaluations, a.bootstraps, a.selected, a.metrics, a.study, a.out_dir)


def size_test_sets(a):
    from krocktrav.learn import sizing

    sized = sizing.run(a.summary, a.config, a.out, a.half_width, a.margin)
    jobs = sum(len(v["seeds"]) for v in sized.values())
    print(f"{a.out}: {jobs} simulation jobs on {len(sized)} test maps")


def travmap(a):
    from krocktrav import config
    from krocktrav.errors import KrockError
    from krocktrav.use import travmap

    if (a.dem is None) == (a.heightmap is None):
        raise KrockError("give the heightmap or DEM once: as the argument or --heightmap")
    path = a.dem or a.heightmap
    out_dir = a.out_dir or travmap.default_out_dir(path)
    # A flag wins over the config; neither: travmap.run takes the schema's defaults.
    tcfg = config.load(a.config)["travmap"] if a.config else {}
    info = travmap.run(
        path,
        model_path=a.model,
        out_dir=out_dir,
        n_headings=a.headings if a.headings is not None else tcfg.get("headings"),
        stride_px=a.stride_px if a.stride_px is not None else tcfg.get("stride_px"),
        geometry_json=a.geometry,
        run_info_json=a.run_info,
        method=a.method,
        threads=a.threads,
        tile_px=a.tile_px,
        member_paths=a.member,
    )
    out = os.path.join(out_dir, info["files"].get("geotiff") or info["files"]["min"])
    print(f"{info['map']}: {info['method']} map in {info['seconds']:.1f} s -> {out}")


def ship_model(a):
    from krocktrav.learn import ship

    card = ship.ship(a.results, a.out_dir, a.point)
    t = card["test"]
    print(
        f"shipped {card['point']} ({card['model']}, {card['file_bytes']:,} bytes): test AUC "
        f"{t['auc_mean']} {t['auc_mean_95']} over {t['maps_in_mean']} maps -> {a.out_dir}"
    )


def probe(a):
    from krocktrav import config
    from krocktrav.use import probe

    cfg = config.load(a.config)
    probe.run(cfg, a.heightmap, a.poses, a.calibration, a.model, a.out, a.figure)


def probe_agreement(a):
    from krocktrav.use import probe

    probe.agreement(a.cells, a.out, a.table, a.figure)


def explain(a):
    import torch

    from krocktrav import config
    from krocktrav.use import explain

    torch.set_num_threads(a.threads)
    cfg = config.load(a.config)
    explain.run(cfg, a.model, a.test, a.patches, a.out_dir, a.samples)


def plan_pairs(a):
    from krocktrav import config
    from krocktrav.nav import bench

    bench.write_pairs(config.load(a.config), a.map, a.heightmap, a.out)


def terrain_maps(a):
    from krocktrav import config
    from krocktrav.nav.terrain_cost import terrain_maps
    from krocktrav.use import oriented_maps
    from krocktrav.world.heightmap import Heightmap

    pc = config.load(a.config)["plan"]
    maps = terrain_maps(Heightmap.load(a.heightmap), pc["terrain"], pc["stride_px"], pc["headings"])
    oriented_maps.save(maps, a.out_dir, map=a.map, method="terrain", terrain=pc["terrain"])


def truth_maps(a):
    from krocktrav import config
    from krocktrav.nav import truth_maps

    truth_maps.run(config.load(a.config), a.map, a.heightmap, a.calibration, a.out_dir)


def oracle(a):
    from krocktrav import config
    from krocktrav.data import oracle

    cfg = config.load(a.config)
    oracle.resimulate(cfg, a.map, a.heightmap, a.test, a.calibration, a.out, a.spawn)


def oracle_summary(a):
    from krocktrav import config
    from krocktrav.learn import ceiling

    n_boot = config.load(a.config)["evaluation"]["bootstrap"]
    ceiling.run(a.oracle, a.predictions, a.selected, n_boot, a.out_dir, a.study)


def plan(a):
    from krocktrav import config
    from krocktrav.nav import planner as planning

    planning.run(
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


def navigate(a):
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


def plan_tune(a):
    from krocktrav import config
    from krocktrav.nav import tune

    tune.run(config.load(a.config), a.trials, a.out, a.study)


def plan_trials(a):
    from krocktrav import config
    from krocktrav.nav import walk

    walk.run_trials(config.load(a.config), a.heightmap, a.plans, a.out_mcap, a.out)


def plan_summary(a):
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


def plan_figure(a):
    from krocktrav.nav import figures

    figures.paths_figure(
        a.heightmap, a.maps, a.maps_info, a.plans, a.trials, a.out, trial_files=a.trial_json
    )


def plan_gif(a):
    from krocktrav import config
    from krocktrav.nav import gif

    cfg = config.load(a.config)
    gif.render_trial(cfg, a.heightmap, a.plans, a.pair, a.out, a.maps, a.maps_info, a.tuning)


def check_config(a):
    from krocktrav import config

    config.load(a.config)
    print(f"{a.config}: valid")
