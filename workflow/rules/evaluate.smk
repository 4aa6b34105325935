rule evaluate:
    input:
        **patch_files(["{map}"]),
        code=code("evaluate"),
        selected=f"{R}/models/selected.json",
        model=f"{R}/models/selected/model.pt",
        test=f"{R}/dataset/test_{{map}}.parquet",
        study=f"{R}/mlflow/study.json",
    output:
        metrics=f"{R}/evaluation/{{map}}.json",
        roc=report(
            f"{R}/evaluation/{{map}}.roc.png",
            caption="../report/roc.rst",
            category="5. Evaluation on the test maps",
            subcategory="ROC curves",
            labels={"map": "{map}"},
        ),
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
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
    params:
        dir=lambda w, input: os.path.dirname(input.patches[0]),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav evaluate --threads {threads} --selected {input.selected:q}"
        " --model {input.model:q} --test {input.test:q} --patches {params.dir:q}"
        " --study {input.study:q} --out {output.metrics:q} --roc {output.roc:q} > {log:q} 2>&1"


rule evaluation_summary:
    input:
        code=code("evaluation-summary"),
        evaluations=expand(f"{R}/evaluation/{{map}}.json", map=ROLES["test"]),
        selected=f"{R}/models/selected.json",
        study=f"{R}/mlflow/study.json",
    output:
        report(
            f"{R}/evaluation/summary.csv",
            caption="../report/evaluation_summary.rst",
            category="5. Evaluation on the test maps",
            subcategory="summary",
        ),
    log:
        f"{R}/logs/evaluation_summary.log",
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    shell:
        "krocktrav evaluation-summary --evaluations {input.evaluations:q}"
        " --selected {input.selected:q} --study {input.study:q} --out {output:q} > {log:q} 2>&1"
