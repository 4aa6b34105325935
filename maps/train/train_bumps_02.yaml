# Bumps, 20-50 cm features
description: "Bumps, 20-50 cm features"
family: bumps
seed: 102
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.02, 0.12]
  period_m: [0.2, 0.5]
