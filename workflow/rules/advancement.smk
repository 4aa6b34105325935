rule advancement:
    input:
        code=code("advancement"),
        poses=f"{R}/poses/{{map}}/seed{{seed}}.parquet",
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        # The steady start and the heading's stride, measured on the flat map.
        calibration=f"{R}/calibration.json",
    output:
        table=f"{R}/advancement/{{map}}/seed{{seed}}.parquet",
        drops=f"{R}/advancement/{{map}}/seed{{seed}}.drops.json",
    log:
        f"{R}/logs/advancement/{{map}}/seed{{seed}}.log",
    benchmark:
        f"{R}/benchmarks/advancement/{{map}}/seed{{seed}}.tsv"
    # Not in `sim`: every advancement job reads calibrate's output, which would join every
    # map's simulations into one connected piece, one SLURM job for the whole campaign.
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg("cleaning", "advancement"),
    shell:
        "krocktrav advancement --config {params.cfg} --logs {input.poses:q}"
        " --heightmap {input.heights:q} --calibration {input.calibration:q}"
        " --out {output.table:q} --drops {output.drops:q}"
        " > {log:q} 2>&1"


rule drops_summary:
    input:
        code=code("drops-summary"),
        drops=expand(
            f"{R}/advancement/{{map}}/seed{{seed}}.drops.json",
            zip,
            **ADVANCEMENT_JOBS,
        ),
    output:
        report(
            f"{R}/advancement/drops_summary.csv",
            caption="../report/drops.rst",
            category="3. Dataset",
        ),
    log:
        f"{R}/logs/drops_summary.log",
    benchmark:
        f"{R}/benchmarks/drops_summary.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    shell:
        "krocktrav drops-summary --drops {input.drops:q} --out {output:q} > {log:q} 2>&1"


rule trajectories:
    # One job draws every map's picture: a figure costs a fraction of a second and leads
    # nowhere, while a job per map paid a process with pandas and matplotlib 45 times.
    input:
        code=code("trajectories"),
        heights=expand(f"{R}/terrain/{{map}}.npy", map=STUDY_MAPS),
        meta=expand(f"{R}/terrain/{{map}}.json", map=STUDY_MAPS),
        advancement=expand(
            f"{R}/advancement/{{map}}/seed{{seed}}.parquet", zip, **ADVANCEMENT_JOBS
        ),
    output:
        [
            report(
                f"{R}/figures/trajectories/{m}.png",
                caption="../report/trajectories.rst",
                category="2. Simulation",
                labels={"map": m},
            )
            for m in STUDY_MAPS
        ],
    log:
        f"{R}/logs/trajectories.log",
    benchmark:
        f"{R}/benchmarks/trajectories.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/data.yaml"
    params:
        cfg=cfg_keys({"advancement": ["window_s"]}),
        maps=" ".join(shlex.quote(m) for m in STUDY_MAPS),
    shell:
        "krocktrav trajectories --maps {params.maps} --heightmap {input.heights:q}"
        " --advancement {input.advancement:q} --config {params.cfg} --out {output:q}"
        " > {log:q} 2>&1"
