# Grooves
description: "Grooves"
family: rails
seed: 931
size_m: [10, 10]
resolution_m: 0.02
params:
  depth_m: [0.03, 0.15]
  width_m: [0.03, 0.25]
  spacing_m: 1.0
