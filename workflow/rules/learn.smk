rule mlflow_init:
    output:
        f"{R}/mlflow/study.json",
    params:
        cfg=cfg("mlflow", "maps", "results"),
    log:
        f"{R}/logs/mlflow_init.log",
    shell:
        "krocktrav mlflow-init --config {params.cfg} --out {output} > {log} 2>&1"


rule train:
    input:
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/p{{point}}/model.pt",
        metrics=f"{R}/models/p{{point}}/metrics.json",
    params:
        # Only this point's hyperparameters: editing one point reruns that point.
        hp=lambda w: shlex.quote(json.dumps(kconfig.sweep_points(config)[int(w.point)])),
        dataset=f"{R}/dataset",
        out_dir=f"{R}/models/p{{point}}",
    log:
        f"{R}/logs/train/p{{point}}.log",
    benchmark:
        f"{R}/benchmarks/train/p{{point}}.tsv"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    shell:
        "{TORCH_ENV} krocktrav train --hp {params.hp} --point {wildcards.point} --threads {threads}"
        " --dataset {params.dataset} --study {input.study} --out-dir {params.out_dir}"
        " > {log} 2>&1"


rule select:
    input:
        expand(f"{R}/models/p{{point}}/metrics.json", point=SWEEP),
    output:
        f"{R}/models/selected.json",
    params:
        cfg=cfg("train"),
    log:
        f"{R}/logs/select.log",
    shell:
        "krocktrav select --config {params.cfg} --models {input} --out {output} > {log} 2>&1"


rule evaluate:
    input:
        selected=f"{R}/models/selected.json",
        test=f"{R}/dataset/test_{{map}}.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        f"{R}/evaluation/{{map}}.json",
    params:
        cfg=cfg("train"),
        dataset=f"{R}/dataset",
    log:
        f"{R}/logs/evaluate/{{map}}.log",
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
    shell:
        "{TORCH_ENV} krocktrav evaluate --config {params.cfg} --selected {input.selected}"
        " --dataset {params.dataset} --test-map {wildcards.map} --study {input.study}"
        " --out {output} > {log} 2>&1"
