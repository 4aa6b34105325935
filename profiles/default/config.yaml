# Local runs: picked up automatically by `snakemake` in this folder. On a cluster use
# `--workflow-profile profiles/slurm` instead (docs/cluster.md). Groups in the rules only
# matter there; locally every job runs on its own, at most `cores` at a time.
cores: all
rerun-incomplete: true
printshellcmds: false
keep-going: false
# The greedy scheduler: the default ILP solves a program at every scheduling round, which
# cost the Snakemake process about a quarter of a core through a 450-job study; with
# uniform single-core jobs there is nothing for it to optimise.
scheduler: greedy
# Snakemake re-runs its scheduler one timespan after every scheduling round, and every job
# that ends starts another such chain: with the default 100/1s, hundreds of rounds a second
# late in a 550-job study (43% of a core for the Snakemake process). Jobs that end wake the
# scheduler anyway; 10 s only bounds the wait at the very end.
max-jobs-per-timespan: 1000/10s
