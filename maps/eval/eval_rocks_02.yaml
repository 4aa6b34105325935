# Rocks laid over bars
description: "Rocks laid over bars"
family: rocks
seed: 982
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.0, 0.04]
  feature_m: 0.15
  base:
    family: bars
    params:
      height_m: [0.04, 0.25]
      width_m: [0.04, 0.2]
      spacing_m: 1.1
