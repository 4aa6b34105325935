# Walls with openings
description: "Walls with openings"
family: walls
seed: 151
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.1, 0.5]
  thickness_m: 0.1
  spacing_m: 1.5
