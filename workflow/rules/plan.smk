# Navigation on the traversability maps (docs/planning.md): seeded start/goal pairs per
# map; on the training maps, tuning walks that choose each map kind's success model and
# threshold (plan/tuning/<kind>.json); on the test maps, per map and method, the plans
# and their walks in PyBullet (closed loop: replanning as the robot walks); one summary,
# figures. SLURM groups (bundled by the profile's group-components): "navprep" a map's
# pairs and terrain maps, "tune" the tuning walks and choice, "navigate" a test map's
# walks (and ground-truth maps), "plan" the summary and figures.


wildcard_constraints:
    method="|".join(METHODS),
    kind="network|terrain",


rule plan_pairs:
    input:
        code=code("plan-pairs"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
    output:
        f"{R}/plan/{{map}}/pairs.json",
    log:
        f"{R}/logs/plan_pairs/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/plan_pairs/{{map}}.tsv"
    group:
        "navprep"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    params:
        cfg=pair_cfg,
    shell:
        "krocktrav plan-pairs --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --out {output:q} > {log:q} 2>&1"


rule terrain_maps:
    input:
        code=code("terrain-maps"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
    output:
        headings=f"{R}/plan/{{map}}/terrain_maps/headings.npy",
        minimum=f"{R}/plan/{{map}}/terrain_maps/min.npy",
        mean=f"{R}/plan/{{map}}/terrain_maps/mean.npy",
        info=f"{R}/plan/{{map}}/terrain_maps/travmap.json",
    log:
        f"{R}/logs/terrain_maps/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/terrain_maps/{{map}}.tsv"
    group:
        "navprep"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    params:
        cfg=plan_cfg(["terrain", "stride_px", "headings"]),
        out_dir=lambda w, output: os.path.dirname(output.info),
    shell:
        "krocktrav terrain-maps --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule truth_maps:
    input:
        code=code("truth-maps"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        calibration=f"{R}/calibration.json",
        urdf=URDF,
    output:
        headings=f"{R}/plan/{{map}}/truth_maps/headings.npy",
        minimum=f"{R}/plan/{{map}}/truth_maps/min.npy",
        mean=f"{R}/plan/{{map}}/truth_maps/mean.npy",
        info=f"{R}/plan/{{map}}/truth_maps/travmap.json",
    log:
        f"{R}/logs/truth_maps/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/truth_maps/{{map}}.tsv"
    group:
        "navigate"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=120,
    params:
        cfg=plan_cfg(
            ["truth", "stride_px", "headings"], "advancement", "patches", walks=True
        ),
        out_dir=lambda w, output: os.path.dirname(output.info),
    shell:
        "krocktrav truth-maps --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --calibration {input.calibration:q}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"


# The network's maps of a tuning map by the model held out from the tuning maps
# (plan.tune.holdout): the travmap rule on that model, without the ensemble's spread and
# out of the report (the tuning maps are training maps).
use rule travmap as holdout_travmap with:
    input:
        unpack(travmap_map),
        code=code("travmap"),
        model=f"{R}/models/holdout/model.pt",
        members=[],
        run_info=[f"{R}/models/holdout/metrics.json"],
        geometry=[f"{R}/dataset/geometry.json"],
    output:
        headings=f"{R}/plan/tune/{{map}}/holdout_maps/headings.npy",
        minimum=f"{R}/plan/tune/{{map}}/holdout_maps/min.npy",
        mean=f"{R}/plan/tune/{{map}}/holdout_maps/mean.npy",
        sidecar=f"{R}/plan/tune/{{map}}/holdout_maps/travmap.json",
        min_png=f"{R}/plan/tune/{{map}}/holdout_maps/min.png",
        headings_png=f"{R}/plan/tune/{{map}}/holdout_maps/headings.png",
        view3d=f"{R}/plan/tune/{{map}}/holdout_maps/view3d.png",
    log:
        f"{R}/logs/holdout_travmap/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/holdout_travmap/{{map}}.tsv"
    shadow:
        SHADOW


# Tuning walks on a training map: every cost variant of plan.tune, every plan walked open
# loop (refused or not), for nav.tune.
rule plan_tune_walks:
    input:
        unpack(lambda w: tune_maps(w.kind, w.map)),
        code=code("navigate"),
        pairs=f"{R}/plan/{{map}}/pairs.json",
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        urdf=URDF,
    output:
        plans=f"{R}/plan/tune/{{map}}/{{kind}}/plans.json",
        mcap=f"{R}/plan/tune/{{map}}/{{kind}}/trials.mcap",
        trials=f"{R}/plan/tune/{{map}}/{{kind}}/trials.json",
    log:
        f"{R}/logs/plan_tune_walks/{{map}}/{{kind}}.log",
    benchmark:
        f"{R}/benchmarks/plan_tune_walks/{{map}}/{{kind}}.tsv"
    group:
        "tune"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        cfg=plan_cfg(TUNE_WALK_KEYS, walks=True, tune=TUNE_VARIANTS),
    shell:
        "krocktrav navigate --tune --config {params.cfg} --map {wildcards.map:q}"
        " --method {wildcards.kind} --heightmap {input.heights:q} --pairs {input.pairs:q}"
        " --maps {input.maps:q} --maps-info {input.maps_info:q} --out-plans {output.plans:q}"
        " --out-mcap {output.mcap:q} --out {output.trials:q} > {log:q} 2>&1"


rule plan_tune:
    input:
        code=code("plan-tune"),
        trials=expand(f"{R}/plan/tune/{{map}}/{{{{kind}}}}/trials.json", map=TUNE_MAPS),
        study=f"{R}/mlflow/study.json",
    output:
        f"{R}/plan/tuning/{{kind}}.json",
    log:
        f"{R}/logs/plan_tune/{{kind}}.log",
    benchmark:
        f"{R}/benchmarks/plan_tune/{{kind}}.tsv"
    group:
        "tune"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    params:
        cfg=plan_cfg([], tune=TUNE_VARIANTS),
    shell:
        "krocktrav plan-tune --config {params.cfg} --trials {input.trials:q}"
        " --out {output:q} --study {input.study:q} > {log:q} 2>&1"


rule navigate:
    input:
        unpack(lambda w: method_inputs(w.method, w.map)),
        code=code("navigate"),
        pairs=f"{R}/plan/{{map}}/pairs.json",
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        urdf=URDF,
    output:
        plans=f"{R}/plan/{{map}}/{{method}}/plans.json",
        mcap=f"{R}/plan/{{map}}/{{method}}/trials.mcap",
        trials=f"{R}/plan/{{map}}/{{method}}/trials.json",
    log:
        f"{R}/logs/navigate/{{map}}/{{method}}.log",
    benchmark:
        f"{R}/benchmarks/navigate/{{map}}/{{method}}.tsv"
    group:
        "navigate"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        cfg=plan_cfg(NAV_KEYS, walks=True),
        maps=lambda w, input: (
            f"--maps {shlex.quote(input.maps)} --maps-info {shlex.quote(input.maps_info)}"
            if "maps" in input.keys()
            else ""
        ),
        tuning=lambda w, input: (
            f"--tuning {shlex.quote(input.tuning)}" if "tuning" in input.keys() else ""
        ),
    shell:
        "krocktrav navigate --config {params.cfg} --map {wildcards.map:q}"
        " --method {wildcards.method} --heightmap {input.heights:q} --pairs {input.pairs:q}"
        " {params.maps} {params.tuning} --out-plans {output.plans:q}"
        " --out-mcap {output.mcap:q} --out {output.trials:q} > {log:q} 2>&1"


rule plan_summary:
    input:
        code=code("plan-summary"),
        trials=lambda w: expand(
            f"{R}/plan/{{map}}/{{method}}/trials.json",
            map=plan_maps(),
            method=PLAN_METHODS,
        ),
        tuning=expand(f"{R}/plan/tuning/{{kind}}.json", kind=TUNE_KINDS),
        study=f"{R}/mlflow/study.json",
    output:
        summary=f"{R}/plan/summary.json",
        csv=f"{R}/plan/summary.csv",
        reliability=report(
            f"{R}/plan/reliability.png",
            caption="../report/plan_reliability.rst",
            category="9. Navigation",
        ),
    log:
        f"{R}/logs/plan_summary.log",
    benchmark:
        f"{R}/benchmarks/plan_summary.tsv"
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    params:
        cfg=plan_cfg(
            ["infeasible_walks", "methods", "min_success", "replan_s", "pairs_per_map"]
        ),
    shell:
        "krocktrav plan-summary --config {params.cfg} --trials {input.trials:q}"
        " --out {output.summary:q} --csv {output.csv:q} --reliability {output.reliability:q}"
        " --tuning {input.tuning:q} --study {input.study:q} > {log:q} 2>&1"


rule plan_figure:
    input:
        unpack(lambda w: oriented_maps(PLAN_BACKGROUND, w.map)),
        code=code("plan-figure"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        plans=expand(f"{R}/plan/{{{{map}}}}/{{method}}/plans.json", method=PLAN_METHODS),
        mcaps=expand(
            f"{R}/plan/{{{{map}}}}/{{method}}/trials.mcap", method=PLAN_METHODS
        ),
        trials=expand(
            f"{R}/plan/{{{{map}}}}/{{method}}/trials.json", method=PLAN_METHODS
        ),
    output:
        report(
            f"{R}/plan/{{map}}/paths.png",
            caption="../report/plan_paths.rst",
            category="9. Navigation",
            labels={"map": "{map}"},
        ),
    log:
        f"{R}/logs/plan_figure/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/plan_figure/{{map}}.tsv"
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    shell:
        "krocktrav plan-figure --heightmap {input.heights:q} --maps {input.maps:q}"
        " --maps-info {input.maps_info:q} --plans {input.plans:q} --trials {input.mcaps:q}"
        " --trial-json {input.trials:q} --out {output:q} > {log:q} 2>&1"


rule plan_gif:
    input:
        unpack(lambda w: method_inputs(PLAN_GIF_METHOD, plan_maps()[0])),
        code=code("plan-gif"),
        plans=lambda w: f"{R}/plan/{plan_maps()[0]}/{PLAN_GIF_METHOD}/plans.json",
        heights=lambda w: f"{R}/terrain/{plan_maps()[0]}.npy",
        meta=lambda w: f"{R}/terrain/{plan_maps()[0]}.json",
        urdf=URDF,
    output:
        report(
            f"{R}/plan/walk.gif",
            caption="../report/plan_walk.rst",
            category="9. Navigation",
        ),
    log:
        f"{R}/logs/plan_gif.log",
    benchmark:
        f"{R}/benchmarks/plan_gif.tsv"
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    resources:
        mem_mb=1500,
    params:
        cfg=plan_cfg(NAV_KEYS + ["gif_fps"], walks=True),
        pair=PLAN["figure_pair"],
        maps=lambda w, input: (
            f"--maps {shlex.quote(input.maps)} --maps-info {shlex.quote(input.maps_info)}"
            if "maps" in input.keys()
            else ""
        ),
        tuning=lambda w, input: (
            f"--tuning {shlex.quote(input.tuning)}" if "tuning" in input.keys() else ""
        ),
    shell:
        "krocktrav plan-gif --config {params.cfg} --heightmap {input.heights:q}"
        " --plans {input.plans:q} --pair {params.pair} {params.maps} {params.tuning}"
        " --out {output:q} > {log:q} 2>&1"
