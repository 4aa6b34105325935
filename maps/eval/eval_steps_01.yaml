# Terraces
description: "Terraces"
family: steps
seed: 921
size_m: [10, 10]
resolution_m: 0.02
params:
  step_m: [0.03, 0.15]
  period_m: [1.5, 2.5]
  levels: 5
