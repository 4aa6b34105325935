# Long slopes with rocks, at height factors 1-7 (steeper samples)
description: "Long slopes with rocks, at height factors 1-7 (steeper samples)"
family: slope
seed: 161
size_m: [10, 10]
resolution_m: 0.02
height_scales: [1, 2, 3, 5, 7]
params:
  height_m: [0.1, 0.3]
  period_m: 4.0
  rocks_m: [0.0, 0.01]
  rock_feature_m: 0.1
