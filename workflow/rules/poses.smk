rule poses:
    input:
        code=code("poses"),
        mcap=f"{R}/sim/{{map}}/seed{{seed}}.mcap",
    output:
        f"{R}/poses/{{map}}/seed{{seed}}.parquet",
    log:
        f"{R}/logs/poses/{{map}}/seed{{seed}}.log",
    benchmark:
        f"{R}/benchmarks/poses/{{map}}/seed{{seed}}.tsv"
    group:
        "sim"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    resources:
        mem_mb=1000,
    shell:
        "krocktrav poses --mcap {input.mcap:q} --out {output:q} > {log:q} 2>&1"
