# Rocks laid over the train_holes_01 map
description: "Rocks laid over the train_holes_01 map"
family: rocks
seed: 186
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.01, 0.06]
  feature_m: 0.2
  base: train_holes_01.yaml
