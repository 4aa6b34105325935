# Tall terraces
description: "Tall terraces"
family: steps
seed: 122
size_m: [10, 10]
resolution_m: 0.02
params:
  step_m: [0.04, 0.2]
  period_m: [2.0, 4.0]
  levels: 6
