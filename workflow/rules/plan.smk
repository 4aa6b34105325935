# Planning on the traversability maps and walking the plans in the simulator
# (docs/planning.md): per plan map, seeded start/goal pairs; per map and method, the
# plans and their trials in PyBullet (one job each, like the campaign's); one summary.
# Target: plan_all in the Snakefile (PLAN_TARGETS; not yet in `all`). Helpers in common.smk.


wildcard_constraints:
    method="network|straight|terrain|truth",


rule plan_pairs:
    input:
        code=code("plan-pairs"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
    output:
        f"{R}/plan/{{map}}/pairs.json",
    log:
        f"{R}/logs/plan_pairs/{{map}}.log",
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    params:
        cfg=plan_cfg(PAIR_KEYS),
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
    group:
        "plan"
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
        "plan"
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
            ["truth", "stride_px", "headings"],
            "simulation",
            "robot",
            "advancement",
            "patches",
        ),
        out_dir=lambda w, output: os.path.dirname(output.info),
    shell:
        "krocktrav truth-maps --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --calibration {input.calibration:q}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule plan:
    input:
        unpack(lambda w: oriented_maps(w.method, w.map)),
        code=code("plan"),
        pairs=f"{R}/plan/{{map}}/pairs.json",
    output:
        f"{R}/plan/{{map}}/{{method}}/plans.json",
    log:
        f"{R}/logs/plan/{{map}}/{{method}}.log",
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    resources:
        mem_mb=2000,
    params:
        cfg=plan_cfg(
            [
                "step_m",
                "turn_radius_m",
                "tolerance_m",
                "clearance_m",
                "start_heading",
                "cost",
            ]
        ),
        maps=lambda w, input: (
            f"--maps {shlex.quote(input.maps)} --maps-info {shlex.quote(input.maps_info)}"
            if "maps" in input.keys()
            else ""
        ),
    shell:
        "krocktrav plan --config {params.cfg} --map {wildcards.map:q} --method {wildcards.method}"
        " --pairs {input.pairs:q} {params.maps} --out {output:q} > {log:q} 2>&1"


rule plan_trials:
    input:
        code=code("plan-trials"),
        plans=f"{R}/plan/{{map}}/{{method}}/plans.json",
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        urdf=URDF,
    output:
        mcap=f"{R}/plan/{{map}}/{{method}}/trials.mcap",
        trials=f"{R}/plan/{{map}}/{{method}}/trials.json",
    log:
        f"{R}/logs/plan_trials/{{map}}/{{method}}.log",
    benchmark:
        f"{R}/benchmarks/plan_trials/{{map}}/{{method}}.tsv"
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=30,
    params:
        cfg=plan_cfg(TRIAL_KEYS, "simulation", "robot"),
    shell:
        "krocktrav plan-trials --config {params.cfg} --heightmap {input.heights:q}"
        " --plans {input.plans:q} --out-mcap {output.mcap:q} --out {output.trials:q}"
        " > {log:q} 2>&1"


rule plan_summary:
    input:
        code=code("plan-summary"),
        trials=lambda w: expand(
            f"{R}/plan/{{map}}/{{method}}/trials.json",
            map=plan_maps(),
            method=PLAN_METHODS,
        ),
        study=f"{R}/mlflow/study.json",
    output:
        summary=f"{R}/plan/summary.json",
        csv=f"{R}/plan/summary.csv",
    log:
        f"{R}/logs/plan_summary.log",
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    shell:
        "krocktrav plan-summary --trials {input.trials:q} --out {output.summary:q}"
        " --csv {output.csv:q} --study {input.study:q} > {log:q} 2>&1"


rule plan_figure:
    input:
        unpack(lambda w: oriented_maps(PLAN_BACKGROUND, w.map)),
        code=code("plan-figure"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        plans=expand(f"{R}/plan/{{{{map}}}}/{{method}}/plans.json", method=PLAN_METHODS),
        trials=expand(
            f"{R}/plan/{{{{map}}}}/{{method}}/trials.mcap", method=PLAN_METHODS
        ),
    output:
        f"{R}/plan/{{map}}/paths.png",
    log:
        f"{R}/logs/plan_figure/{{map}}.log",
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    shell:
        "krocktrav plan-figure --heightmap {input.heights:q} --maps {input.maps:q}"
        " --maps-info {input.maps_info:q} --plans {input.plans:q} --trials {input.trials:q}"
        " --out {output:q} > {log:q} 2>&1"


rule plan_gif:
    input:
        code=code("plan-gif"),
        plans=lambda w: f"{R}/plan/{plan_maps()[0]}/{PLAN_GIF_METHOD}/plans.json",
        heights=lambda w: f"{R}/terrain/{plan_maps()[0]}.npy",
        meta=lambda w: f"{R}/terrain/{plan_maps()[0]}.json",
        urdf=URDF,
    output:
        f"{R}/plan/walk.gif",
    log:
        f"{R}/logs/plan_gif.log",
    group:
        "plan"
    shadow:
        SHADOW
    conda:
        "../../envs/planning.yaml"
    resources:
        mem_mb=1500,
    params:
        cfg=plan_cfg(TRIAL_KEYS + ["gif_fps"], "simulation", "robot"),
        pair=PLAN["figure_pair"],
    shell:
        "krocktrav plan-gif --config {params.cfg} --heightmap {input.heights:q}"
        " --plans {input.plans:q} --pair {params.pair} --out {output:q} > {log:q} 2>&1"
