# Ramps 8-28 deg, 30 deg heading
description: "Ramps 8-28 deg, 30 deg heading"
family: ramps
seed: 971
size_m: [10, 10]
resolution_m: 0.02
params:
  angle_deg: [8, 28]
  rise_m: 0.35
  period_m: 3.5
  direction_deg: 30
  rocks_m: [0.0, 0.025]
