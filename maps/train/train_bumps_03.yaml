# Bumps, 0.5-1 m features
description: "Bumps, 0.5-1 m features"
family: bumps
seed: 103
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.03, 0.25]
  period_m: [0.5, 1.0]
