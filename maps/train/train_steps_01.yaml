# Low terraces
description: "Low terraces"
family: steps
seed: 121
size_m: [10, 10]
resolution_m: 0.02
params:
  step_m: [0.02, 0.12]
  period_m: [1.0, 2.0]
  levels: 4
