# The model that ships with the package (krocktrav.models): the study's one-pass network
# and its model card, refreshed from this study's results. Not part of `all`: run
# `snakemake ship_model` after a finished study, then commit the three files.

SHIP_POINT = f"p{_models.index('onepass')}" if "onepass" in _models else None
SHIP_DIR = "workflow/krocktrav/models"


rule ship_model:
    input:
        code=code("ship-model"),
        model=f"{R}/models/{SHIP_POINT}/model.pt",
        metrics=f"{R}/models/{SHIP_POINT}/metrics.json",
        selected=f"{R}/models/selected.json",
        train=f"{R}/dataset/train.parquet",
        models=f"{R}/evaluation/models.csv",
        summary=f"{R}/evaluation/summary.json",
        evaluations=expand(f"{R}/evaluation/{{map}}.json", map=ROLES["test"]),
    output:
        model=f"{SHIP_DIR}/onepass.pt",
        card=f"{SHIP_DIR}/onepass.card.json",
        card_md=f"{SHIP_DIR}/onepass.card.md",
    log:
        f"{R}/logs/ship_model.log",
    conda:
        "../../envs/learning.yaml"
    params:
        # The results folder and the package folder, from the files themselves.
        results=lambda w, input: os.path.dirname(os.path.dirname(input.selected)),
        point=SHIP_POINT,
        out_dir=lambda w, output: os.path.dirname(output.model),
    shell:
        "krocktrav ship-model --results {params.results:q} --point {params.point}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"
