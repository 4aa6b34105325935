# A small study that runs the whole DAG in a few minutes on 2 cores:
#   snakemake --cores all --configfile tests/configs/small.yaml
maps_dir: tests/maps
results: results/small
maps:
  train: [small_bumps, small_steps]
  validation: []
  test: [small_test]
  calibration: small_flat
simulation:
  seeds: [0, 1]
  calibration_seeds: [0]
  episodes_per_job: 3
  episode_s: 6.0
patches:
  rate_hz: 10
dataset:
  validation_by: runs
  validation_fraction: 0.25
train:
  model: microresnet
  epochs: 2
  batch_size: 64
  sweep:
    - {lr: 0.001}
    - {lr: 0.003}
probe:
  maps: [small_probe]
  seeds: [0, 1]
