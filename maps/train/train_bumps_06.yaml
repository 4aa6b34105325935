# Fractal hills, three octaves
description: "Fractal hills, three octaves"
family: bumps
seed: 106
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.05, 0.5]
  period_m: [2.0, 1.0]
  octaves: 3
