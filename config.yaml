# The full study (see README.md). Every key is documented in
# workflow/krocktrav/schemas/config.schema.yaml; unknown keys stop the run.
maps_dir: maps
results: results
maps:
  train: ["train_*"]
  validation: []
  test: ["eval_*", "real_*"]
  calibration: flat
robot:
  urdf: robots/krock/krock.urdf
  gait: normal
simulation:
  seeds: [0, 1]
  calibration_seeds: [0, 1]
  episodes_per_job: 25
  episode_s: 10.0
  pose_rate_hz: 50
  spawn: random
advancement:
  window_s: 2.0
patches:
  rate_hz: 5
dataset:
  validation_by: runs
  validation_fraction: 0.1
train:
  model: microresnet
  epochs: 5
  batch_size: 128
  sweep:
    - {lr: 0.001}
    - {lr: 0.003}
plan:  # the default study's small planning benchmark; configs/plan-benchmark.yaml is the real one
  maps: [eval_walls_01, eval_bars_01, eval_holes_01, eval_rocks_01]
  pairs_per_map: 2
