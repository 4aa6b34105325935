# Bars 5-25 cm high, 3-25 cm wide
description: "Bars 5-25 cm high, 3-25 cm wide"
family: bars
seed: 941
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.05, 0.25]
  width_m: [0.03, 0.25]
  spacing_m: 1.2
