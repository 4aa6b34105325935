rule mlflow_init:
    input:
        code=code("mlflow-init"),
    output:
        f"{R}/mlflow/study.json",
    log:
        f"{R}/logs/mlflow_init.log",
    group:
        "prep"
    # Not shadowed: it creates the store in place, and the store records its own path.
    conda:
        "../../envs/learning.yaml"
    params:
        cfg=cfg("mlflow", "results"),
        train_maps=ROLES["train"],
    shell:
        "krocktrav mlflow-init --config {params.cfg} --train-maps {params.train_maps:q}"
        " --out {output:q} > {log:q} 2>&1"


rule train:
    input:
        **patch_files(TRAIN_MAPS),
        code=code("train"),
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        train_geometry=f"{R}/dataset/geometry.json",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/p{{point}}/model.pt",
        metrics=f"{R}/models/p{{point}}/metrics.json",
    log:
        f"{R}/logs/train/p{{point}}.log",
    benchmark:
        f"{R}/benchmarks/train/p{{point}}.tsv"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    params:
        # Only this point's hyperparameters: editing one point reruns that point.
        hp=lambda w: shlex.quote(
            json.dumps(kconfig.sweep_points(config)[int(w.point)], sort_keys=True)
        ),
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.model),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --hp {params.hp} --point {wildcards.point} --threads {threads}"
        " --train {input.train:q} --validation {input.validation:q} --patches {params.dirs:q}"
        " --geometry {input.train_geometry:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule select:
    input:
        code=code("select"),
        metrics=expand(f"{R}/models/p{{point}}/metrics.json", point=SWEEP),
        models=expand(f"{R}/models/p{{point}}/model.pt", point=SWEEP),
    output:
        selected=f"{R}/models/selected.json",
        model=f"{R}/models/selected/model.pt",
    log:
        f"{R}/logs/select.log",
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    shell:
        "krocktrav select --metrics {input.metrics:q}"
        " --models {input.models:q} --out {output.selected:q} --out-model {output.model:q}"
        " > {log:q} 2>&1"
