# Holes
description: "Holes"
family: holes
seed: 911
size_m: [10, 10]
resolution_m: 0.02
# Random spawns land tilted in holes (10-22% of episodes > 0.3 rad): start on flat ground.
spawn: flat
params:
  depth_m: [0.04, 0.3]
  fill: [0.08, 0.35]
  period_m: 0.7
