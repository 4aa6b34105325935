# Bumps, 15-40 cm features
description: "Bumps, 15-40 cm features"
family: bumps
seed: 901
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.01, 0.1]
  period_m: [0.15, 0.4]
