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
plan:  # small_test is 5 x 6 m: shorter pairs nearer the edge
  maps: ["*"]
  pairs_per_map: 2
  min_distance_m: 2.0
  max_distance_m: 3.5
  edge_margin_m: 1.0
  time_limit_s: 20.0
