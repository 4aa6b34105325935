# Test sets sized to rank, on top of the study's config:
#   snakemake --cores all --configfile config.yaml configs/test-sets.yaml
# Five simulation jobs (250 runs) on every test map instead of one: the AUC interval over
# runs narrows about as 1 / sqrt(runs) (docs/patches.md, "Test sets sized to rank", gives
# each map's runs for +-0.03). Only the test maps' new simulations and what reads their
# runs rerun (patches, test sets, evaluation, the oracle's sample, Grad-CAM): no
# training, no traversability map, no navigation (tests/test_workflow.py). Kept out of
# the default study for its cost: on a finished default study it ran 215 jobs in 11 min
# 38 s on the 2-core development machine (2026-12-24), 1,344 CPU-s (simulation 520).
simulation:
  test_seeds: [0, 1, 2, 3, 4]
