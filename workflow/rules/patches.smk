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
        " --calibration {input.calibration:q}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"
