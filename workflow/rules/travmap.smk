rule travmap:
    input:
        unpack(travmap_map),
        code=code("travmap"),
        model=TRAVMAP_MODEL,
        members=TRAVMAP_MEMBERS,
        run_info=TRAVMAP_RUN_INFO,
        geometry=travmap_geometry,
    output:
        **(
            {
                "spread": f"{R}/travmap/{{map}}/spread.npy",
                "spread_png": report(
                    f"{R}/travmap/{{map}}/spread.png",
                    caption="../report/travmap_spread.rst",
                    category="8. Traversability maps",
                    subcategory="ensemble spread",
                    labels={"map": "{map}"},
                ),
            }
            if TRAVMAP_MEMBERS
            else {}
        ),
        headings=f"{R}/travmap/{{map}}/headings.npy",
        minimum=f"{R}/travmap/{{map}}/min.npy",
        mean=f"{R}/travmap/{{map}}/mean.npy",
        sidecar=f"{R}/travmap/{{map}}/travmap.json",
        min_png=report(
            f"{R}/travmap/{{map}}/min.png",
            caption="../report/travmap_min.rst",
            category="8. Traversability maps",
            subcategory="minimum over headings",
            labels={"map": "{map}"},
        ),
        headings_png=report(
            f"{R}/travmap/{{map}}/headings.png",
            caption="../report/travmap_headings.rst",
            category="8. Traversability maps",
            subcategory="8 headings",
            labels={"map": "{map}"},
        ),
        view3d=report(
            f"{R}/travmap/{{map}}/view3d.png",
            caption="../report/travmap_3d.rst",
            category="8. Traversability maps",
            subcategory="3-D view",
            labels={"map": "{map}"},
        ),
        # With an ensemble (train.ensemble): the spread of its members' probabilities.
    log:
        f"{R}/logs/travmap/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/travmap/{{map}}.tsv"
    wildcard_constraints:
        map=r"[^/]+",
    group:
        "post"
    conda:
        "../../envs/learning.yaml"
    threads: config["train"]["threads"]
    resources:
        mem_mb=3000,
    params:
        cfg=cfg_keys({"travmap": ["headings", "stride_px"]}),
        geometry=lambda w, input: [f"--geometry={f}" for f in input.geometry],
        run_info=lambda w, input: [f"--run-info={f}" for f in input.run_info],
        members=lambda w, input: [f"--member={f}" for f in input.members],
        out_dir=lambda w, output: os.path.dirname(output.sidecar),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav travmap --heightmap {input.heights:q} --model {input.model:q}"
        " --config {params.cfg} {params.geometry:q}"
        " {params.run_info:q} {params.members:q} --threads {threads}"
        " --out-dir {params.out_dir:q} > {log:q} 2>&1"
