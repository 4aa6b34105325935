# Narrow shallow grooves
description: "Narrow shallow grooves"
family: rails
seed: 131
size_m: [10, 10]
resolution_m: 0.02
params:
  depth_m: [0.02, 0.1]
  width_m: [0.02, 0.15]
  spacing_m: 0.8
