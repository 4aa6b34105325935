# The body's reach over the window on the training maps (every patch covers it).
rule footprint:
    input:
        code=code("footprint"),
        # The first round's runs: a second round's cut the same patches (common.smk).
        poses=[
            f"{R}/poses/{m}/seed{s}.parquet"
            for m in TRAIN_MAPS
            for s in first_round_seeds(m)
        ],
        advancement=[
            f"{R}/advancement/{m}/seed{s}.parquet"
            for m in TRAIN_MAPS
            for s in first_round_seeds(m)
        ],
        urdf=URDF,
    output:
        f"{R}/footprint.json",
    log:
        f"{R}/logs/footprint.log",
    benchmark:
        f"{R}/benchmarks/footprint.tsv"
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg_keys(
            {
                "footprint": ["quantile", "samples_per_map", "every_s", "seed"],
                "advancement": ["window_s"],
                "robot": ["urdf"],
            }
        ),
    shell:
        "krocktrav footprint --config {params.cfg} --poses {input.poses:q}"
        " --advancement {input.advancement:q} --out {output:q} > {log:q} 2>&1"


rule patches:
    input:
        code=code("patches"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        nodata=f"{R}/terrain/{{map}}.nodata.npy",  # patches touching it are flagged
        advancement=lambda w: expand(
            f"{R}/advancement/{w.map}/seed{{seed}}.parquet", seed=seeds(w.map)
        ),
        drops=lambda w: expand(
            f"{R}/advancement/{w.map}/seed{{seed}}.drops.json", seed=seeds(w.map)
        ),
        calibration=f"{R}/calibration.json",
        footprint=f"{R}/footprint.json",
    output:
        patches=f"{R}/patches/{{map}}/patches.npy",
        samples=f"{R}/patches/{{map}}/samples.parquet",
        geometry=f"{R}/patches/{{map}}/geometry.json",
    log:
        f"{R}/logs/patches/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/patches/{{map}}.tsv"
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    resources:
        mem_mb=3000,
    params:
        cfg=cfg("patches"),
        out_dir=lambda w, output: os.path.dirname(output.patches),
    shell:
        "krocktrav patches --config {params.cfg} --heightmap {input.heights:q}"
        " --advancement {input.advancement:q} --drops {input.drops:q}"
        " --calibration {input.calibration:q} --footprint {input.footprint:q}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"
