# Walls with openings
description: "Walls with openings"
family: walls
seed: 951
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.15, 0.6]
  thickness_m: 0.15
  spacing_m: 1.8
