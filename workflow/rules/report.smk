# Figures made only for the report (`snakemake --report`, docs/explain.md): Krock walking.


rule robot_walk:
    input:
        code=code("render-robot"),
        urdf=URDF,
    output:
        report(
            directory(f"{R}/figures/robot"),
            patterns=["{name}.gif", "frame_{frame,0020}.png"],
            caption="../report/robot.rst",
            category="1. Robot and terrain",
        ),
    log:
        f"{R}/logs/robot_walk.log",
    benchmark:
        f"{R}/benchmarks/robot_walk.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/explain.yaml"
    params:
        cfg=cfg_keys({"robot": ["gait"]}),
    shell:
        "krocktrav render-robot --urdf {input.urdf:q} --config {params.cfg} --seconds 4"
        " --fps 10 --out-dir {output:q} > {log:q} 2>&1"
