# Training: one job per sweep point, selection on validation only, the learning curve and
# the ensemble of the selected configuration.

# The sweep points (POINTS, common.smk) and the learning-curve models lc<percent> (the
# selected configuration on a share of the training runs).
LC = {f"lc{f * 100:g}": f for f in config["train"]["learning_curve"]["fractions"]}
# Ensemble members ENS (common.smk): the maps' model's configuration with the seed + k.
MODELS = POINTS + list(LC) + ENS


rule mlflow_init:
    input:
        code=code("mlflow-init"),
    # The local store is an output too (none with a tracking server). It belongs to the
    # study: when this rule reruns (its config section or code changed), a new store starts.
    output:
        **({"store": f"{R}/mlflow.db"} if not config["mlflow"]["tracking_uri"] else {}),
        study=f"{R}/mlflow/study.json",
    log:
        f"{R}/logs/mlflow_init.log",
    benchmark:
        f"{R}/benchmarks/mlflow_init.tsv"
    group:
        "prep"
    # Not shadowed: it creates the store in place, and the store records its own path.
    conda:
        "../../envs/learning.yaml"
    params:
        cfg=cfg("mlflow"),
        train_maps=ROLES["train"],
    shell:
        "krocktrav mlflow-init --config {params.cfg} --train-maps {params.train_maps:q}"
        " --out {output.study:q} > {log:q} 2>&1"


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
        cfg=cfg_keys({"train": ["device"]}),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --hp {params.hp} --name p{wildcards.point}"
        " --threads {threads} --config {params.cfg}"
        " --train {input.train:q} --validation {input.validation:q} --patches {params.dirs:q}"
        " --geometry {input.train_geometry:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule select:
    input:
        code=code("select"),
        metrics=expand(f"{R}/models/{{name}}/metrics.json", name=POINTS),
        models=expand(f"{R}/models/{{name}}/model.pt", name=POINTS),
        study=f"{R}/mlflow/study.json",
    output:
        selected=f"{R}/models/selected.json",
        model=f"{R}/models/selected/model.pt",
        table=report(
            f"{R}/models/sweep.csv",
            caption="../report/sweep.rst",
            category="4. Learning",
            subcategory="sweep",
        ),
    log:
        f"{R}/logs/select.log",
    benchmark:
        f"{R}/benchmarks/select.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    shell:
        "krocktrav select --metrics {input.metrics:q} --models {input.models:q}"
        " --study {input.study:q} --out {output.selected:q} --out-model {output.model:q}"
        " --out-table {output.table:q} > {log:q} 2>&1"


rule learning_curve:
    input:
        **patch_files(TRAIN_MAPS),
        code=code("train"),
        selected=f"{R}/models/selected.json",
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        train_geometry=f"{R}/dataset/geometry.json",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/lc{{pct}}/model.pt",
        metrics=f"{R}/models/lc{{pct}}/metrics.json",
    log:
        f"{R}/logs/train/lc{{pct}}.log",
    benchmark:
        f"{R}/benchmarks/train/lc{{pct}}.tsv"
    # Between select and evaluate, which are in this group: a job outside it would sit
    # between two jobs of one group, which Snakemake refuses.
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    params:
        fraction=lambda w: LC[f"lc{w.pct}"],
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.model),
        cfg=cfg_keys({"train": ["device", "learning_curve.seed"]}),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --selected {input.selected:q} --name lc{wildcards.pct}"
        " --fraction {params.fraction} --threads {threads} --config {params.cfg}"
        " --train {input.train:q} --validation {input.validation:q} --patches {params.dirs:q}"
        " --geometry {input.train_geometry:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"


rule ensemble_member:
    input:
        **patch_files(TRAIN_MAPS),
        code=code("train"),
        base=ENS_BASE_INFO,
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        train_geometry=f"{R}/dataset/geometry.json",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/ens{{k}}/model.pt",
        metrics=f"{R}/models/ens{{k}}/metrics.json",
    log:
        f"{R}/logs/train/ens{{k}}.log",
    benchmark:
        f"{R}/benchmarks/train/ens{{k}}.tsv"
    wildcard_constraints:
        k=r"[1-9][0-9]*",
    # Between select and evaluate, as learning_curve.
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    params:
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.model),
        cfg=cfg_keys({"train": ["device"]}),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --selected {input.base:q} --name ens{wildcards.k}"
        " --member {wildcards.k} --threads {threads} --config {params.cfg}"
        " --train {input.train:q} --validation {input.validation:q} --patches {params.dirs:q}"
        " --geometry {input.train_geometry:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"


# The maps' configuration trained without the tuning maps (plan.tune.holdout): their
# network maps for nav.tune come from it (rule holdout_travmap).
rule holdout_model:
    input:
        **patch_files(TRAIN_MAPS),
        code=code("train"),
        base=ENS_BASE_INFO,
        train=f"{R}/dataset/train.parquet",
        validation=f"{R}/dataset/validation.parquet",
        train_geometry=f"{R}/dataset/geometry.json",
        study=f"{R}/mlflow/study.json",
    output:
        model=f"{R}/models/holdout/model.pt",
        metrics=f"{R}/models/holdout/metrics.json",
    log:
        f"{R}/logs/train/holdout.log",
    benchmark:
        f"{R}/benchmarks/train/holdout.tsv"
    # Between select and evaluate, as learning_curve.
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=6000,
        runtime=120,
    params:
        maps=TUNE_MAPS,
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.model),
        cfg=cfg_keys({"train": ["device"]}),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav train --selected {input.base:q} --name holdout"
        " --exclude-maps {params.maps:q} --threads {threads} --config {params.cfg}"
        " --train {input.train:q} --validation {input.validation:q} --patches {params.dirs:q}"
        " --geometry {input.train_geometry:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"
