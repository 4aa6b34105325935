# Slopes with rocks at height factors 1 and 4
description: "Slopes with rocks at height factors 1 and 4"
family: slope
seed: 961
size_m: [10, 10]
resolution_m: 0.02
height_scales: [1, 4]
params:
  height_m: [0.1, 0.3]
  period_m: 3.5
  rocks_m: [0.0, 0.015]
  rock_feature_m: 0.15
