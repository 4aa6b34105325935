# Rock texture, 10 cm (5 px) features
description: "Rock texture, 10 cm (5 px) features"
family: rocks
seed: 181
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.0, 0.16]
  feature_m: 0.1
