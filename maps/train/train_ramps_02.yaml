# Ramps climbing along y to 50 cm
description: "Ramps climbing along y to 50 cm"
family: ramps
seed: 172
size_m: [10, 12]
resolution_m: 0.02
params:
  angle_deg: [5, 25]
  rise_m: 0.5
  period_m: 5.0
  direction_deg: 90
  rocks_m: [0.0, 0.02]
