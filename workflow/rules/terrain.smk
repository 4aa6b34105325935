rule terrain:
    input:
        code=code("terrain"),
        # The spec and every file it reads (base specs, imported DEMs).
        spec=spec,
        data=lambda w: kspec.spec_inputs(MAPS[w.map].spec_path)[1:],
    output:
        heights=f"{R}/terrain/{{map}}.npy",
        meta=f"{R}/terrain/{{map}}.json",
        # The no-data mask of an imported DEM (all False for a procedural map).
        nodata=f"{R}/terrain/{{map}}.nodata.npy",
        preview=f"{R}/terrain/{{map}}.png",
    log:
        f"{R}/logs/terrain/{{map}}.log",
    benchmark:
        f"{R}/benchmarks/terrain/{{map}}.tsv"
    group:
        "sim"
    shadow:
        SHADOW
    conda:
        "../../envs/terrain.yaml"
    params:
        scale=lambda w: MAPS[w.map].height_scale,
    shell:
        "krocktrav terrain --spec {input.spec:q} --height-scale {params.scale}"
        " --out {output.heights:q} --preview {output.preview:q} > {log:q} 2>&1"


rule contact_sheet:
    input:
        code=code("contact-sheet"),
        heights=expand(f"{R}/terrain/{{map}}.npy", map=STUDY_MAPS + [CAL]),
        meta=expand(f"{R}/terrain/{{map}}.json", map=STUDY_MAPS + [CAL]),
    output:
        report(
            f"{R}/terrain/contact_sheet.png",
            caption="../report/contact_sheet.rst",
            category="1. Robot and terrain",
        ),
    log:
        f"{R}/logs/terrain/contact_sheet.log",
    benchmark:
        f"{R}/benchmarks/terrain/contact_sheet.tsv"
    group:
        "post"
    shadow:
        SHADOW
    conda:
        "../../envs/terrain.yaml"
    shell:
        "krocktrav contact-sheet --inputs {input.heights:q} --out {output:q} > {log:q} 2>&1"
