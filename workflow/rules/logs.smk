rule logs:
    input:
        code=code("logs"),
        mcap=f"{R}/sim/{{map}}/seed{{seed}}.mcap",
    output:
        f"{R}/logs/{{map}}/seed{{seed}}.parquet",
    log:
        f"{R}/logs/logs/{{map}}/seed{{seed}}.log",
    group:
        "sim"
    conda:
        "../../envs/simulation.yaml"
    resources:
        mem_mb=1000,
    shell:
        "krocktrav logs --mcap {input.mcap} --out {output} > {log} 2>&1"


rule advancement:
    input:
        code=code("advancement"),
        logs=f"{R}/logs/{{map}}/seed{{seed}}.parquet",
        heights=f"{R}/terrain/{{map}}.npy",
    output:
        table=f"{R}/advancement/{{map}}/seed{{seed}}.parquet",
        drops=f"{R}/advancement/{{map}}/seed{{seed}}.drops.json",
    log:
        f"{R}/logs/advancement/{{map}}/seed{{seed}}.log",
    group:
        "sim"
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg("cleaning", "advancement"),
    shell:
        "krocktrav advancement --config {params.cfg} --logs {input.logs}"
        " --heightmap {input.heights} --out {output.table} --drops {output.drops}"
        " > {log} 2>&1"


rule calibrate:
    input:
        code=code("advancement"),
        logs=expand(f"{R}/logs/{CAL}/seed{{seed}}.parquet", seed=seeds(CAL)),
        heights=f"{R}/terrain/{CAL}.npy",
    output:
        f"{R}/calibration.json",
    log:
        f"{R}/logs/calibrate.log",
    group:
        "prep"
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg("cleaning", "advancement"),
    shell:
        "krocktrav calibrate --config {params.cfg} --logs {input.logs}"
        " --heightmap {input.heights} --out {output} > {log} 2>&1"


rule drops_summary:
    input:
        expand(
            f"{R}/advancement/{{map}}/seed{{seed}}.drops.json",
            zip,
            **ADVANCEMENT_JOBS,
        ),
    output:
        f"{R}/advancement/drops_summary.csv",
    log:
        f"{R}/logs/drops_summary.log",
    group:
        "post"
    conda:
        "../../envs/simulation.yaml"
    shell:
        "krocktrav drops-summary --drops {input} --out {output} > {log} 2>&1"


rule trajectories:
    input:
        code=code("figures"),
        heights=f"{R}/terrain/{{map}}.npy",
        advancement=lambda w: expand(
            f"{R}/advancement/{w.map}/seed{{seed}}.parquet", seed=seeds(w.map)
        ),
    output:
        f"{R}/figures/trajectories/{{map}}.png",
    log:
        f"{R}/logs/trajectories/{{map}}.log",
    group:
        "sim"
    conda:
        "../../envs/terrain.yaml"
    params:
        window=config["advancement"]["window_s"],
    shell:
        "krocktrav trajectories --heightmap {input.heights} --advancement {input.advancement}"
        " --window-s {params.window} --out {output} > {log} 2>&1"
