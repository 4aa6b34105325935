# Single steps along the noise zero line (k*sign)
description: "Single steps along the noise zero line (k*sign)"
family: steps
seed: 123
size_m: [10, 10]
resolution_m: 0.02
# Random spawns start tilted on a step edge (8-11% of episodes > 0.3 rad): start on a terrace.
spawn: flat
params:
  step_m: [0.03, 0.3]
  period_m: [1.0, 3.0]
  levels: 1
