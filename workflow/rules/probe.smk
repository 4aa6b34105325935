# The simulator against the network on hand-made terrain (docs/explain.md): the probe
# maps are generated, simulated and converted to poses by the ordinary rules; these two
# rules compare, per cell, the selected model with the simulator's episodes.


rule probe:
    input:
        code=code("probe"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        poses=lambda w: expand(
            f"{R}/poses/{w.map}/seed{{seed}}.parquet", seed=seeds(w.map)
        ),
        calibration=f"{R}/calibration.json",
        model=f"{R}/models/selected/model.pt",
    output:
        cells=f"{R}/probe/{{map}}.parquet",
        figure=report(
            f"{R}/figures/probe/{{map}}.png",
            caption="../report/probe_map.rst",
            category="7. Network against simulator",
            subcategory="per probe map",
            labels={"map": "{map}"},
        ),
    log:
        f"{R}/logs/probe/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/probe/{{map}}.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/explain.yaml"
    threads: config["train"]["threads"]
    params:
        cfg=cfg("cleaning", "advancement", "patches"),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav probe --config {params.cfg} --heightmap {input.heights:q}"
        " --poses {input.poses:q} --calibration {input.calibration:q} --model {input.model:q}"
        " --out {output.cells:q} --figure {output.figure:q} > {log:q} 2>&1"


rule probe_agreement:
    input:
        code=code("probe-agreement"),
        cells=expand(f"{R}/probe/{{map}}.parquet", map=PROBE_MAPS),
    output:
        summary=f"{R}/probe/agreement.json",
        table=report(
            f"{R}/probe/disagreements.csv",
            caption="../report/probe_disagreements.rst",
            category="7. Network against simulator",
            subcategory="agreement",
        ),
        figure=report(
            f"{R}/figures/probe/agreement.png",
            caption="../report/probe_agreement.rst",
            category="7. Network against simulator",
            subcategory="agreement",
        ),
    log:
        f"{R}/logs/probe/agreement.log",
    benchmark:
        f"{R}/benchmarks/probe/agreement.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/explain.yaml"
    shell:
        "krocktrav probe-agreement --cells {input.cells:q} --out {output.summary:q}"
        " --table {output.table:q} --figure {output.figure:q} > {log:q} 2>&1"
