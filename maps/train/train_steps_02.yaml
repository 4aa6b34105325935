# Tall terraces
description: "Tall terraces"
family: steps
seed: 122
size_m: [10, 10]
resolution_m: 0.02
# Random spawns start tilted on a step edge (8-11% of episodes > 0.3 rad): start on a terrace.
spawn: flat
params:
  step_m: [0.04, 0.2]
  period_m: [2.0, 4.0]
  levels: 6
