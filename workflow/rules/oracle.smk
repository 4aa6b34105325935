# The simulator's own ceiling (data.oracle, learn.ceiling): on each test map a seeded
# sample of its poses is re-simulated `oracle.repeats` times; the summary scores the
# repeats' leave-one-out mean and the selected network on the same labels. The
# re-simulation reads no model: retraining reruns only the summary.


rule oracle:
    input:
        code=code("oracle"),
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        nodata=f"{R}/terrain/{{map}}.nodata.npy",
        test=f"{R}/dataset/test_{{map}}.parquet",
        calibration=f"{R}/calibration.json",
        urdf=URDF,
    output:
        f"{R}/oracle/{{map}}.parquet",
    log:
        f"{R}/logs/oracle/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/oracle/{{map}}.tsv"
    group:
        "oracle"
    shadow:
        SHADOW
    conda:
        "../../envs/simulation.yaml"
    threads: 1
    resources:
        mem_mb=1500,
    params:
        cfg=shlex.quote(json.dumps(kparams.oracle(config), sort_keys=True)),
        # The map's own spawn strategy, as its simulation had (the replay draws the same).
        spawn=lambda w: MAPS[w.map].spawn or config["simulation"]["spawn"],
    shell:
        "krocktrav oracle --config {params.cfg} --map {wildcards.map:q}"
        " --heightmap {input.heights:q} --test {input.test:q}"
        " --calibration {input.calibration:q} --spawn {params.spawn} --out {output:q}"
        " > {log:q} 2>&1"


rule oracle_summary:
    input:
        code=code("oracle-summary"),
        oracle=expand(f"{R}/oracle/{{map}}.parquet", map=ROLES["test"]),
        predictions=expand(
            f"{R}/evaluation/{{map}}.predictions.parquet", map=ROLES["test"]
        ),
        selected=f"{R}/models/selected.json",
        study=f"{R}/mlflow/study.json",
    output:
        summary=report(
            f"{R}/oracle/summary.csv",
            caption="../report/oracle_summary.rst",
            category="5. Evaluation on the test maps",
            subcategory="the simulator's ceiling",
        ),
        json=f"{R}/oracle/summary.json",
        figure=report(
            f"{R}/oracle/ceiling.png",
            caption="../report/oracle_ceiling.rst",
            category="5. Evaluation on the test maps",
            subcategory="the simulator's ceiling",
        ),
    log:
        f"{R}/logs/oracle_summary.log",
    benchmark:
        f"{R}/benchmarks/oracle_summary.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/learning.yaml"
    params:
        cfg=cfg_keys({"evaluation": ["bootstrap"]}),
        out_dir=lambda w, output: os.path.dirname(output.summary),
    shell:
        "krocktrav oracle-summary --config {params.cfg} --oracle {input.oracle:q}"
        " --predictions {input.predictions:q} --selected {input.selected:q}"
        " --study {input.study:q} --out-dir {params.out_dir:q} > {log:q} 2>&1"
