# Bumps on flat ground (positive part)
description: "Bumps on flat ground (positive part)"
family: bumps
seed: 105
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.05, 0.35]
  period_m: [0.3, 0.6]
  positive: true
