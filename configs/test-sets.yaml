# Test sets sized to rank: written by `krocktrav size-test-sets` from results/evaluation/summary.csv
# (half width +-0.03, margin 1.25). Use: snakemake --cores all --configfile config.yaml configs/test-sets.yaml
# Per map: its runs and AUC half width in that study -> its simulation jobs.
#   eval_bars_01: 293 runs, +-0.027 -> 6 jobs
#   eval_bumps_01: 576 runs, +-0.029 -> 12 jobs
#   eval_bumps_02: 237 runs, +-0.024 -> 5 jobs
#   eval_holes_01: 142 runs, +-0.015 -> 3 jobs
#   eval_rails_01: 242 runs, +-0.027 -> 5 jobs
#   eval_ramps_01: 484 runs, +-0.025 -> 10 jobs
#   eval_rocks_01: 243 runs, +-0.028 -> 5 jobs
#   eval_rocks_02: 340 runs, +-0.027 -> 7 jobs
#   eval_slope_01_x1: one class, no AUC -> 1 job
#   eval_slope_01_x4: 482 runs, +-0.025 -> 10 jobs
#   eval_steps_01: 148 runs, +-0.018 -> 3 jobs
#   eval_walls_01: 50 runs, +-0.008 -> 1 job
#   real_jacksboro: 245 runs, +-0.027 -> 5 jobs
simulation:
  test_seeds:
    eval_bars_01: [0, 1, 2, 3, 4, 5]
    eval_bumps_01: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
    eval_bumps_02: [0, 1, 2, 3, 4]
    eval_holes_01: [0, 1, 2]
    eval_rails_01: [0, 1, 2, 3, 4]
    eval_ramps_01: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    eval_rocks_01: [0, 1, 2, 3, 4]
    eval_rocks_02: [0, 1, 2, 3, 4, 5, 6]
    eval_slope_01_x1: [0]
    eval_slope_01_x4: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
    eval_steps_01: [0, 1, 2]
    eval_walls_01: [0]
    real_jacksboro: [0, 1, 2, 3, 4]
