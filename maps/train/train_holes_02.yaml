# Large holes, non-square map
description: "Large holes, non-square map"
family: holes
seed: 112
size_m: [8, 12]
resolution_m: 0.02
# Random spawns land tilted in holes (10-22% of episodes > 0.3 rad): start on flat ground.
spawn: flat
params:
  depth_m: [0.05, 0.4]
  fill: [0.1, 0.4]
  period_m: 1.0
