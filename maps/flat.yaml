# The calibration map: flat ground, where the robot's mean advancement sets the threshold.
description: "Flat calibration ground"
family: flat
seed: 0
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: 0.0
