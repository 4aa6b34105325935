# Rocks laid over terraces
description: "Rocks laid over terraces"
family: rocks
seed: 184
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.0, 0.05]
  feature_m: 0.1
  base:
    family: steps
    params:
      step_m: [0.02, 0.1]
      period_m: [1.5, 3.0]
