# Ramps 5-30 deg to 30 cm plateaus, rocks
description: "Ramps 5-30 deg to 30 cm plateaus, rocks"
family: ramps
seed: 171
size_m: [10, 10]
resolution_m: 0.02
params:
  angle_deg: [5, 30]
  rise_m: 0.3
  period_m: 4.0
  rocks_m: [0.0, 0.03]
