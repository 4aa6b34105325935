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
  epochs: 4
  tail_epochs: 1
  batch_size: 128
  sweep:
    - {model: [microresnet7_se, microresnet3, cnn], lr: [0.001, 0.003], seed: [0]}
    - {model: [hog_rf], seed: [0]}
