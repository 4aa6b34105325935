# Rocks laid over 1 m bumps
description: "Rocks laid over 1 m bumps"
family: rocks
seed: 185
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.0, 0.05]
  feature_m: [0.1, 0.25]
  base:
    family: bumps
    params:
      height_m: [0.03, 0.2]
      period_m: 1.0
