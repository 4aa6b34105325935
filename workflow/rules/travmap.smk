def travmap_map(wildcards):
    """The map's heights; an unknown map name stops the plan with a message naming it."""
    if wildcards.map not in MAPS:
        known = ", ".join(sorted(MAPS)[:12]) + (", ..." if len(MAPS) > 12 else "")
        raise WorkflowError(
            f"{R}/travmap/{wildcards.map}/: map '{wildcards.map}' is not defined in "
            f"{config['maps_dir']}/ (known: {known}); add a spec there (maps/README.md)"
        )
    return {
        "heights": f"{R}/terrain/{wildcards.map}.npy",
        "meta": f"{R}/terrain/{wildcards.map}.json",
        "nodata": f"{R}/terrain/{wildcards.map}.nodata.npy",  # unknown on the maps
    }


rule travmap:
    input:
        unpack(travmap_map),
        code=code("travmap"),
        model=TRAVMAP_MODEL,
        run_info=TRAVMAP_RUN_INFO,
        geometry=travmap_geometry,
    output:
        headings=f"{R}/travmap/{{map}}/headings.npy",
        minimum=f"{R}/travmap/{{map}}/min.npy",
        mean=f"{R}/travmap/{{map}}/mean.npy",
        sidecar=f"{R}/travmap/{{map}}/travmap.json",
        min_png=f"{R}/travmap/{{map}}/min.png",
        headings_png=f"{R}/travmap/{{map}}/headings.png",
        view3d=f"{R}/travmap/{{map}}/view3d.png",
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
        headings=config["travmap"]["headings"],
        stride=config["travmap"]["stride_px"],
        geometry=lambda w, input: [f"--geometry={f}" for f in input.geometry],
        run_info=lambda w, input: [f"--run-info={f}" for f in input.run_info],
        out_dir=lambda w, output: os.path.dirname(output.sidecar),
        malloc=TORCH_ENV,
    shell:
        "{params.malloc} krocktrav travmap --heightmap {input.heights:q} --model {input.model:q}"
        " --headings {params.headings} --stride-px {params.stride} {params.geometry:q}"
        " {params.run_info:q} --threads {threads} --out-dir {params.out_dir:q} > {log:q} 2>&1"
