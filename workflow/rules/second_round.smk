# A second campaign round where the first-round model is uncertain (config second_round,
# docs/learning.md): that model's traversability maps of each training map, from which
# the round's simulation jobs draw their spawns (krocktrav.sim.second_round).


rule acquisition:
    input:
        unpack(travmap_map),
        code=code("travmap"),
        model=SECOND_MODEL,
    output:
        headings=f"{R}/second_round/{{map}}/headings.npy",
        minimum=f"{R}/second_round/{{map}}/min.npy",
        mean=f"{R}/second_round/{{map}}/mean.npy",
        sidecar=f"{R}/second_round/{{map}}/travmap.json",
        min_png=f"{R}/second_round/{{map}}/min.png",
        headings_png=f"{R}/second_round/{{map}}/headings.png",
        view3d=f"{R}/second_round/{{map}}/view3d.png",
    log:
        f"{R}/logs/acquisition/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/acquisition/{{map}}.tsv"
    group:
        "sim"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
    params:
        cfg=cfg_keys({"travmap": ["headings", "stride_px"]}),
        out_dir=lambda w, output: os.path.dirname(output.sidecar),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav travmap --heightmap {input.heights:q}"
        " --model {input.model:q} --config {params.cfg} --threads {threads}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"
