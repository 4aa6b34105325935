# Hills, 1-2 m features, non-square map
description: "Hills, 1-2 m features, non-square map"
family: bumps
seed: 104
size_m: [12, 8]
resolution_m: 0.02
params:
  height_m: [0.05, 0.4]
  period_m: [1.0, 2.0]
