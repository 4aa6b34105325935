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
  # One job of 50 runs per map: the same runs as two seeds of 25, half the jobs (each job
  # builds its terrain once, and every job costs Snakemake and the later stages a start).
  seeds: [0]
  calibration_seeds: [0, 1]
  episodes_per_job: 50
  episode_s: 10.0
  pose_rate_hz: 50
  spawn: random
advancement:
  window_s: 2.0
patches:
  # One sample per 0.4 s of a run (the robot moves ~14 cm): poses closer than that see
  # nearly the same patch and window, and would double the training time for little.
  rate_hz: 2.5
dataset:
  validation_by: runs
  validation_fraction: 0.1
train:
  # The thesis schedule, shortened to the 2-core budget: 2 one-cycle epochs, 1 low-rate
  # epoch (benchmarks/train_speed.py sizes it).
  epochs: 2
  tail_epochs: 1
  batch_size: 128
  # 7 points: the thesis's MicroResNet7x7-SE on two seeds (the seed spread tells a tie
  # from a win; at lr 0.001 it scored the same as at 0.003 within 0.002, so that second
  # rate gave way to the navigation stage in the 30-minute budget), its 3x3 variant and
  # the wheeled-robot paper's CNN at lr 0.001, the HOG + random-forest baseline on two
  # seeds and the one-pass network.
  sweep:
    - {model: [microresnet7_se], lr: [0.003], seed: [0, 1]}
    - {model: [microresnet3, cnn], lr: [0.001], seed: [0]}
    - {model: [hog_rf], seed: [0, 1]}
    # The one-pass network (docs/travmap.md): its AUC beside the others.
    - {model: [onepass], lr: [0.003], seed: [0]}
  learning_curve: {fractions: [0.1, 0.3]}
# Traversability maps of every test map (32 headings, 10 cm) by the one-pass network: a
# map in seconds where cutting and classifying 320,000 patches per map takes minutes
# (docs/travmap.md); its test AUC stands beside the selected model's in the tables.
travmap:
  model: onepass
# The simulator against the network on hand-made terrain (maps/probe/, docs/explain.md).
probe:
  maps: ["probe_*"]
  seeds: [0, 1, 2]
# Navigation on the traversability maps (docs/planning.md): on every test map, seeded
# start/goal pairs planned and walked by the network (closed and open loop), the
# terrain-only cost and the straight line; the refusal threshold and success model of
# each are chosen on training maps (plan.tune). Sized so that the paired interval of
# network minus terrain-only is about +-0.08 (configs/plan-benchmark.yaml: the oracle).
plan:
  maps: ["*"]
  pairs_per_map: 14
  # terrain_open walks the terrain cost's refused plans too: with network_open and the
  # straight line, three walks on every pair (the feasibility reference needs them).
  methods: [network, network_open, terrain, terrain_open, straight]
  # Cost variants: failure_m, and the heading tolerance (the maps read at the worst of
  # +-2 heading steps; the network's only: the terrain cost is the same at every heading).
  # Measured on this study's training maps (tuning walks, failure_m 10), the right
  # decisions were 0.900, 0.914, 0.929, 0.914, 0.914 at 0, 11.25, 22.5, 33.75, 45 deg.
  tune:
    maps: ["train_*_01"]
    pairs_per_map: 10
    failure_m: [10.0, 40.0]
    heading_tolerance_deg: [0.0, 22.5]
