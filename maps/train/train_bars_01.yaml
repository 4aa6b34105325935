# Bars 3-30 cm high, 2-30 cm wide
description: "Bars 3-30 cm high, 2-30 cm wide"
family: bars
seed: 141
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.03, 0.3]
  width_m: [0.02, 0.3]
  spacing_m: 1.0
