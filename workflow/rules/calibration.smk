rule calibrate:
    input:
        code=code("calibrate"),
        poses=expand(f"{R}/poses/{CAL}/seed{{seed}}.parquet", seed=seeds(CAL)),
        heights=f"{R}/terrain/{CAL}.npy",
        meta=f"{R}/terrain/{CAL}.json",
        urdf=URDF,
    output:
        f"{R}/calibration.json",
    log:
        f"{R}/logs/calibrate.log",
    benchmark:
        f"{R}/benchmarks/calibrate.tsv"
    # With the advancement jobs, which all read its output (in `sim` it would join every
    # map's simulations into one SLURM job).
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg("cleaning", "advancement", "robot"),
    shell:
        "krocktrav calibrate --config {params.cfg} --logs {input.poses:q}"
        " --heightmap {input.heights:q} --out {output:q} > {log:q} 2>&1"
