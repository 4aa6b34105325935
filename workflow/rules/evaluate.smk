# Evaluation: one job per test map scores every model of the study (the selected one, the
# other sweep points, the learning curve); one summary over the set of maps.


rule evaluate:
    input:
        **patch_files(["{map}"]),
        code=code("evaluate"),
        selected=f"{R}/models/selected.json",
        models=expand(f"{R}/models/{{name}}/model.pt", name=MODELS),
        test=f"{R}/dataset/test_{{map}}.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        metrics=f"{R}/evaluation/{{map}}.json",
        figure=report(
            f"{R}/evaluation/{{map}}.png",
            caption="../report/evaluation_map.rst",
            category="5. Evaluation on the test maps",
            subcategory="ROC, precision-recall and reliability",
            labels={"map": "{map}"},
        ),
        predictions=f"{R}/evaluation/{{map}}.predictions.parquet",
        bootstrap=f"{R}/evaluation/{{map}}.bootstrap.parquet",
    log:
        f"{R}/logs/evaluate/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/evaluate/{{map}}.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["evaluation"]["threads"]
    resources:
        mem_mb=3000,
    params:
        dir=lambda w, input: os.path.dirname(input.patches[0]),
        cfg=cfg_keys({"evaluation": ["bootstrap", "threshold"], "train": ["device"]}),
        malloc=TORCH_ENV,
        ensemble_base=ENS_BASE,
    shell:
        "{params.malloc} krocktrav evaluate --threads {threads} --config {params.cfg}"
        " --selected {input.selected:q} --models {input.models:q} --test {input.test:q}"
        " --patches {params.dir:q} --study {input.study:q} --out {output.metrics:q}"
        " --predictions {output.predictions:q} --bootstrap-out {output.bootstrap:q}"
        " --figure {output.figure:q} --ensemble-base {params.ensemble_base}"
        " > {log:q} 2>&1"


rule evaluation_summary:
    input:
        code=code("evaluation-summary"),
        evaluations=expand(f"{R}/evaluation/{{map}}.json", map=ROLES["test"]),
        bootstraps=expand(
            f"{R}/evaluation/{{map}}.bootstrap.parquet", map=ROLES["test"]
        ),
        metrics=expand(f"{R}/models/{{name}}/metrics.json", name=MODELS),
        selected=f"{R}/models/selected.json",
        study=f"{R}/mlflow/study.json",
    output:
        summary=report(
            f"{R}/evaluation/summary.csv",
            caption="../report/evaluation_summary.rst",
            category="5. Evaluation on the test maps",
            subcategory="summary",
        ),
        models=f"{R}/evaluation/models.csv",
        curve=f"{R}/evaluation/learning_curve.csv",
        curve_png=report(
            f"{R}/evaluation/learning_curve.png",
            caption="../report/learning_curve.rst",
            category="4. Learning",
            subcategory="learning curve",
        ),
        json=f"{R}/evaluation/summary.json",
    log:
        f"{R}/logs/evaluation_summary.log",
    benchmark:
        f"{R}/benchmarks/evaluation_summary.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    params:
        out_dir=lambda w, output: os.path.dirname(output.summary),
    shell:
        "krocktrav evaluation-summary --evaluations {input.evaluations:q}"
        " --bootstraps {input.bootstraps:q} --metrics {input.metrics:q}"
        " --selected {input.selected:q} --study {input.study:q} --out-dir {params.out_dir:q}"
        " > {log:q} 2>&1"
