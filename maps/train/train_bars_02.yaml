# Low thin bars, dense
description: "Low thin bars, dense"
family: bars
seed: 142
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.03, 0.15]
  width_m: [0.02, 0.1]
  spacing_m: 0.7
