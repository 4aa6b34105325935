# Local runs: picked up automatically by `snakemake` in this folder. On a cluster use
# `--workflow-profile profiles/slurm` instead (docs/cluster.md). Groups in the rules only
# matter there; locally every job runs on its own, at most `cores` at a time.
cores: all
rerun-incomplete: true
printshellcmds: false
keep-going: false
