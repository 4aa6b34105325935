rule simulate:
    input:
        code=code("simulate"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        nodata=f"{R}/terrain/{{map}}.nodata.npy",  # spawns avoid no-data
        urdf=URDF,
        # A second round's uncertain job: the first-round model's maps of the map.
        acquisition=acquisition,
    output:
        f"{R}/sim/{{map}}/seed{{seed}}.mcap",
    log:
        f"{R}/logs/simulate/{{map}}/seed{{seed}}.log",
    benchmark:
        f"{R}/benchmarks/simulate/{{map}}/seed{{seed}}.tsv"
    group:
        "sim"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    threads: 1
    resources:
        mem_mb=1500,
        runtime=20,
    params:
        cfg=lambda w: sim_cfg(w.map, w.seed),
        # The map's own spawn strategy (spec field), else the config's.
        spawn=lambda w: MAPS[w.map].spawn or config["simulation"]["spawn"],
        acquisition=lambda w, input: [
            f"--acquisition={os.path.dirname(f)}" for f in input.acquisition[:1]
        ],
    shell:
        "krocktrav simulate --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --seed {wildcards.seed} --spawn {params.spawn}"
        " {params.acquisition:q}"
        " --out {output:q} > {log:q} 2>&1"
