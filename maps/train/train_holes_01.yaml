# Small holes, depth and density ramped
description: "Small holes, depth and density ramped"
family: holes
seed: 111
size_m: [10, 10]
resolution_m: 0.02
# Random spawns land tilted in holes (10-22% of episodes > 0.3 rad): start on flat ground.
spawn: flat
params:
  depth_m: [0.03, 0.2]
  fill: [0.05, 0.3]
  period_m: 0.5
