# What the selected model looks at: Grad-CAM galleries of four groups of test samples
# (docs/explain.md); for the HOG + random-forest baseline, its feature importances.

EXPLAIN_GROUPS = (
    "confident_traversable",
    "confident_not_traversable",
    "false_positives",
    "false_negatives",
)


rule explain:
    input:
        **patch_files(ROLES["test"]),
        code=code("explain"),
        model=f"{R}/models/selected/model.pt",
        test=expand(f"{R}/dataset/test_{{map}}.parquet", map=ROLES["test"]),
    output:
        **{
            g: report(
                f"{R}/figures/explain/{g}.png",
                caption=f"../report/explain.rst",
                category="6. What the network looks at",
                labels={"group": g.replace("_", " ")},
            )
            for g in EXPLAIN_GROUPS
        },
        samples=f"{R}/explain/samples.parquet",
    log:
        f"{R}/logs/explain.log",
    benchmark:
        f"{R}/benchmarks/explain.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/explain.yaml"
    threads: config["train"]["threads"]
    params:
        cfg=cfg("explain"),
        dirs=lambda w, input: patch_dirs(input.patches),
        out_dir=lambda w, output: os.path.dirname(output.false_negatives),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav explain --config {params.cfg} --threads {threads}"
        " --model {input.model:q} --test {input.test:q} --patches {params.dirs:q}"
        " --out-dir {params.out_dir:q} --samples {output.samples:q} > {log:q} 2>&1"
