# Tall thick walls, fewer openings
description: "Tall thick walls, fewer openings"
family: walls
seed: 152
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.2, 0.8]
  thickness_m: 0.2
  spacing_m: 1.5
  gap_fraction: [0.7, 0.2]
