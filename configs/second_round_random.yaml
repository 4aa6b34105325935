# The random twin of configs/second_round_uncertain.yaml: the same second round of one
# more seed of 50 runs on every training map, with spawns drawn as the first round's
# (simulation.spawn), so that both spend the same simulated seconds. Run by
# benchmarks/second_round.py (see the other file), or by hand on a finished default study:
#   .venv/bin/snakemake results/second_round_random/evaluation/models.csv --cores all \
#     --configfile configs/second_round_random.yaml
results: results/second_round_random
second_round:
  seeds: [1]
  spawn: random
# Only the one-pass network, on two seeds (the seed spread tells a gain from noise):
# the first round's map model, retrained on both rounds.
train:
  sweep:
    - {model: [onepass], lr: [0.003], seed: [0, 1]}
  learning_curve: {fractions: []}
  ensemble: {members: 1}
travmap:
  model: onepass
