# Diagonal ramps 10-35 deg
description: "Diagonal ramps 10-35 deg"
family: ramps
seed: 173
size_m: [10, 10]
resolution_m: 0.02
params:
  angle_deg: [10, 35]
  rise_m: 0.2
  period_m: 3.0
  direction_deg: 45
  rocks_m: [0.0, 0.02]
