rule dataset:
    input:
        **patch_files(TRAIN_MAPS),
        code=code("dataset"),
    output:
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        geometry=f"{R}/dataset/geometry.json",
    log:
        f"{R}/logs/dataset.log",
    benchmark:
        f"{R}/benchmarks/dataset.tsv"
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/data.yaml"
    params:
        # Only what decides the training and validation sets: adding a test map changes
        # nothing here.
        cfg=cfg("dataset"),
        train=ROLES["train"],
        validation=ROLES["validation"],
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.train),
    shell:
        "krocktrav dataset --config {params.cfg} --train-maps {params.train:q}"
        " --validation-maps {params.validation:q} --patches {params.dirs:q}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule test_set:
    input:
        **patch_files(["{map}"]),
        code=code("test-set"),
        train_geometry=f"{R}/dataset/geometry.json",
    output:
        f"{R}/dataset/test_{{map}}.parquet",
    log:
        f"{R}/logs/test_set/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/test_set/{{map}}.tsv"
    group:
        "prep"
    shadow:
        SHADOW
    conda:
        "../../envs/data.yaml"
    params:
        dir=lambda w, input: os.path.dirname(input.patches[0]),
    shell:
        "krocktrav test-set --patches {params.dir:q} --geometry {input.train_geometry:q}"
        " --out {output:q} > {log:q} 2>&1"


rule dataset_card:
    input:
        **patch_files(STUDY_MAPS),
        code=code("dataset-card"),
        splits=[f"{R}/dataset/train.parquet", f"{R}/dataset/validation.parquet"]
        + expand(f"{R}/dataset/test_{{map}}.parquet", map=ROLES["test"]),
    output:
        card=f"{R}/dataset/card.json",
        card_md=report(
            f"{R}/dataset/card.md", caption="../report/card.rst", category="3. Dataset"
        ),
        histogram=report(
            f"{R}/dataset/advancement.png",
            caption="../report/advancement.rst",
            category="3. Dataset",
        ),
        gallery=report(
            f"{R}/dataset/gallery.png",
            caption="../report/gallery.rst",
            category="3. Dataset",
        ),
    log:
        f"{R}/logs/dataset_card.log",
    benchmark:
        f"{R}/benchmarks/dataset_card.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/data.yaml"
    params:
        cfg=cfg("dataset"),
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.card),
    shell:
        "krocktrav dataset-card --config {params.cfg} --splits {input.splits:q}"
        " --patches {params.dirs:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"
