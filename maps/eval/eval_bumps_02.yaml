# Hills 0.7-1.5 m, non-square map
description: "Hills 0.7-1.5 m, non-square map"
family: bumps
seed: 902
size_m: [11, 9]
resolution_m: 0.02
params:
  height_m: [0.05, 0.35]
  period_m: [0.7, 1.5]
  octaves: 2
