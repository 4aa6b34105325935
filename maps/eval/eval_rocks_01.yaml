# Rock texture, 10-30 cm features
description: "Rock texture, 10-30 cm features"
family: rocks
seed: 981
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.02, 0.22]
  feature_m: [0.1, 0.3]
