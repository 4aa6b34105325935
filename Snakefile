# The whole study: terrains -> simulation -> logs -> advancement -> patches -> dataset
# -> training sweep -> selection (validation only) -> evaluation on held-out maps.
# Stages live in workflow/rules/, one file each; helpers in common.smk.


configfile: "config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/terrain.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/poses.smk"
include: "workflow/rules/advancement.smk"
include: "workflow/rules/calibration.smk"
include: "workflow/rules/patches.smk"
include: "workflow/rules/dataset.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/plan.smk"


rule all:
    default_target: True
    input:
        evaluation=f"{R}/evaluation/summary.csv",
        contact_sheet=f"{R}/terrain/contact_sheet.png",
        trajectories=expand(f"{R}/figures/trajectories/{{map}}.png", map=STUDY_MAPS),
        drops=f"{R}/advancement/drops_summary.csv",
        card=f"{R}/dataset/card.json",


# The planning benchmark (rules/plan.smk); the network method needs the traversability
# maps (rule travmap).
rule plan_all:
    input:
        PLAN_TARGETS,
