# Terraces
description: "Terraces"
family: steps
seed: 921
size_m: [10, 10]
resolution_m: 0.02
# Random spawns start tilted on a step edge (8-11% of episodes > 0.3 rad): start on a terrace.
spawn: flat
params:
  step_m: [0.03, 0.15]
  period_m: [1.5, 2.5]
  levels: 5
