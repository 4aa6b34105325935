# High wide bars, non-square map
description: "High wide bars, non-square map"
family: bars
seed: 143
size_m: [12, 8]
resolution_m: 0.02
params:
  height_m: [0.1, 0.3]
  width_m: [0.1, 0.3]
  spacing_m: 1.5
