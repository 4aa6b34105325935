# The whole study: terrains -> simulation -> logs -> advancement -> patches -> dataset
# -> training sweep -> selection (validation only) -> evaluation on held-out maps
# -> traversability maps of the test and apply maps.
# Stages live in workflow/rules/, one file each; helpers in common.smk.


configfile: "config.yaml"


# `snakemake --report results/report.html`: the study on one page (docs/explain.md).
report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/terrain.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/second_round.smk"
include: "workflow/rules/poses.smk"
include: "workflow/rules/advancement.smk"
include: "workflow/rules/calibration.smk"
include: "workflow/rules/patches.smk"
include: "workflow/rules/dataset.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/oracle.smk"
include: "workflow/rules/travmap.smk"
include: "workflow/rules/explain.smk"
include: "workflow/rules/probe.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/plan.smk"
include: "workflow/rules/ship.smk"


rule all:
    default_target: True
    input:
        evaluation=f"{R}/evaluation/summary.csv",
        oracle=[f"{R}/oracle/summary.csv"] if config["oracle"]["poses_per_map"] else [],
        contact_sheet=f"{R}/terrain/contact_sheet.png",
        trajectories=expand(f"{R}/figures/trajectories/{{map}}.png", map=STUDY_MAPS),
        drops=f"{R}/advancement/drops_summary.csv",
        card=f"{R}/dataset/card.json",
        travmaps=expand(f"{R}/travmap/{{map}}/min.png", map=TRAVMAP_MAPS),
        explain=expand(f"{R}/figures/explain/{{group}}.png", group=EXPLAIN_GROUPS),
        probe=[f"{R}/figures/probe/agreement.png"] if PROBE_MAPS else [],
        robot=f"{R}/figures/robot",
        plan=PLAN_TARGETS,


# The planning benchmark (rules/plan.smk); the network method needs the traversability
# maps (rule travmap).
rule plan_all:
    input:
        PLAN_TARGETS,
