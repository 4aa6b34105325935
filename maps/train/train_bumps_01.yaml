# Fine bumps, 10-20 cm features
description: "Fine bumps, 10-20 cm features"
family: bumps
seed: 101
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.02, 0.14]
  period_m: [0.1, 0.2]
