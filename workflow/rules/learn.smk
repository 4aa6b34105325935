rule mlflow_init:
    output:
        f"{R}/mlflow/study.json",
    log:
        f"{R}/logs/mlflow_init.log",
    group:
        "prep"
    conda:
        "../../envs/learning.yaml"
    params:
        cfg=cfg("mlflow", "maps", "results"),
    shell:
        "krocktrav mlflow-init --config {params.cfg} --out {output} > {log} 2>&1"


rule train:
    input:
        code=code("train", "models", "dataset", "metrics"),
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/p{{point}}/model.pt",
        metrics=f"{R}/models/p{{point}}/metrics.json",
    log:
        f"{R}/logs/train/p{{point}}.log",
    benchmark:
        f"{R}/benchmarks/train/p{{point}}.tsv"
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    params:
        # Only this point's hyperparameters: editing one point reruns that point.
        hp=lambda w: shlex.quote(json.dumps(kconfig.sweep_points(config)[int(w.point)])),
        dataset=lambda w, input: os.path.dirname(input.train),
        out_dir=lambda w, output: os.path.dirname(output.model),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --hp {params.hp} --point {wildcards.point} --threads {threads}"
        " --dataset {params.dataset} --study {input.study} --out-dir {params.out_dir}"
        " > {log} 2>&1"


rule select:
    input:
        expand(f"{R}/models/p{{point}}/metrics.json", point=SWEEP),
    output:
        f"{R}/models/selected.json",
    log:
        f"{R}/logs/select.log",
    group:
        "post"
    conda:
        "../../envs/learning.yaml"
    params:
        cfg=cfg("train"),
    shell:
        "krocktrav select --config {params.cfg} --models {input} --out {output} > {log} 2>&1"


rule evaluate:
    input:
        code=code("evaluate", "train", "models", "metrics"),
        selected=f"{R}/models/selected.json",
        test=f"{R}/dataset/test_{{map}}.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        f"{R}/evaluation/{{map}}.json",
    log:
        f"{R}/logs/evaluate/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/evaluate/{{map}}.tsv"
    group:
        "post"
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
    params:
        cfg=cfg("train"),
        dataset=lambda w, input: os.path.dirname(input.test),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav evaluate --config {params.cfg} --selected {input.selected}"
        " --dataset {params.dataset} --test-map {wildcards.map} --study {input.study}"
        " --out {output} > {log} 2>&1"


rule evaluation_summary:
    input:
        code=code("evaluate"),
        evaluations=expand(f"{R}/evaluation/{{map}}.json", map=ROLES["test"]),
        selected=f"{R}/models/selected.json",
        study=f"{R}/mlflow/study.json",
    output:
        f"{R}/evaluation/summary.csv",
    log:
        f"{R}/logs/evaluation_summary.log",
    group:
        "post"
    conda:
        "../../envs/learning.yaml"
    shell:
        "krocktrav evaluation-summary --evaluations {input.evaluations}"
        " --selected {input.selected} --study {input.study} --out {output} > {log} 2>&1"
