# A second campaign round where the first-round model is uncertain (active sampling),
# laid over config.yaml on a finished default study (docs/learning.md, "A second round
# where the model is uncertain"). One more seed of 50 runs on every training map, each
# spawn drawn among the 20% of (place, heading) where the default study's one-pass
# network (sweep point p6) is least sure over the first metre ahead; its twin,
# configs/second_round_random.yaml, spends the same simulated seconds on random spawns.
# benchmarks/second_round.py runs both on a study's results and compares them:
#   .venv/bin/python benchmarks/second_round.py --results results --doc docs/learning.md
# It copies the first round's terrain, logs and patches into results/second_round_uncertain/
# and asks for evaluation/models.csv, as this would by hand:
#   .venv/bin/snakemake results/second_round_uncertain/evaluation/models.csv --cores all \
#     --configfile configs/second_round_uncertain.yaml
results: results/second_round_uncertain
second_round:
  seeds: [1]
  spawn: uncertain
  model: results/models/p6/model.pt
# Only the one-pass network, on two seeds (the seed spread tells a gain from noise):
# the model that chose the spawns, retrained on both rounds.
train:
  sweep:
    - {model: [onepass], lr: [0.003], seed: [0, 1]}
  learning_curve: {fractions: []}
  ensemble: {members: 1}
travmap:
  model: onepass
