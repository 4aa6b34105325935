rule patches:
    input:
        code=code("patches", "heightmap", "robot", "advancement"),
        heights=f"{R}/terrain/{{map}}.npy",
        advancement=lambda w: expand(
            f"{R}/advancement/{w.map}/seed{{seed}}.parquet", seed=seeds(w.map)
        ),
        calibration=f"{R}/calibration.json",
        urdf=config["robot"]["urdf"],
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
    conda:
        "../../envs/simulation.yaml"
    resources:
        mem_mb=3000,
    params:
        cfg=cfg("patches", "robot"),
        out_dir=lambda w, output: os.path.dirname(output.patches),
    shell:
        "krocktrav patches --config {params.cfg} --heightmap {input.heights}"
        " --advancement {input.advancement} --calibration {input.calibration}"
        " --out-dir {params.out_dir} > {log} 2>&1"


rule dataset:
    input:
        samples=expand(f"{R}/patches/{{map}}/samples.parquet", map=STUDY_MAPS),
        geometry=expand(f"{R}/patches/{{map}}/geometry.json", map=STUDY_MAPS),
        code=code("dataset"),
    output:
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        tests=expand(f"{R}/dataset/test_{{map}}.parquet", map=ROLES["test"]),
        card=f"{R}/dataset/card.json",
        card_md=f"{R}/dataset/card.md",
        histogram=f"{R}/dataset/advancement.png",
        gallery=f"{R}/dataset/gallery.png",
    log:
        f"{R}/logs/dataset.log",
    group:
        "prep"
    conda:
        "../../envs/simulation.yaml"
    params:
        cfg=cfg("dataset", "maps"),
        dirs=lambda w, input: [os.path.dirname(f) for f in input.samples],
        out_dir=lambda w, output: os.path.dirname(output.card),
    shell:
        "krocktrav dataset --config {params.cfg} --patches {params.dirs}"
        " --out-dir {params.out_dir} > {log} 2>&1"
