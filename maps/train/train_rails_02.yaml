# Wide deep grooves
description: "Wide deep grooves"
family: rails
seed: 132
size_m: [10, 10]
resolution_m: 0.02
params:
  depth_m: [0.05, 0.2]
  width_m: [0.05, 0.3]
  spacing_m: 1.2
