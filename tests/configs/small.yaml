# A small study that runs the whole DAG in a few minutes on 2 cores (small_test is 7 x 7 m
# so that enough runs keep clear of its edge to give both classes):
#   snakemake --cores all --configfile tests/configs/small.yaml
maps_dir: tests/maps
results: results/small
maps:
  train: [small_bumps, small_steps]
  validation: []
  test: [small_test]
  apply: [small_dem]  # a PNG scan with no-data: maps only
  calibration: small_flat
simulation:
  seeds: [0, 1]
  calibration_seeds: [0]
  # Test maps get more runs than training maps (docs/patches.md, test sets sized to rank).
  test_seeds: [0, 1, 2]
  # 8 s episodes: the gait is steady after ~2.3 s and a window is 2 s, so each run gives
  # about 3.5 s of labelled poses.
  episodes_per_job: 4
  episode_s: 8.0
  # Small maps (5-6 m): spawns nearer the edge than the default 1.2 m.
  spawn_margin_m: 0.6
patches:
  rate_hz: 10
dataset:
  validation_by: runs
  validation_fraction: 0.25
train:
  epochs: 2
  tail_epochs: 1
  batch_size: 64
  # 3 points: a network on two seeds (a seed spread), and the feature baseline.
  sweep:
    - {model: [cnn], lr: [0.003], seed: [0, 1]}
    - {model: [hog_rf], seed: [0]}
  learning_curve: {fractions: [0.3]}
  ensemble: {members: 2}  # the selected model and ens1
evaluation:
  bootstrap: 200
travmap:  # 8 headings at 20 cm: a few seconds by the patch path, with the selected model
  model: selected
  headings: 8
  stride_px: 10
probe:
  maps: [small_probe]
  seeds: [0, 1]
plan:  # small_test is 7 x 7 m of bumps: shorter pairs nearer the edge, shorter easy ends
  maps: ["*"]
  pairs_per_map: 2
  min_distance_m: 2.0
  max_distance_m: 3.5
  edge_margin_m: 1.0
  easy_above: 0.8
  clear_m: 0.4
  time_limit_s: 20.0
  # The threshold and success model chosen on one training map, one cost variant.
  tune: {maps: [small_bumps], pairs_per_map: 2, failure_m: [20.0]}
oracle:  # 6 poses of small_test's first 2 runs of each seed, 2 repeats each
  poses_per_map: 6
  repeats: 2
  replay_episodes: 2
