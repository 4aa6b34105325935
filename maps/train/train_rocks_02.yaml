# Rock texture, 20 cm (10 px) features
description: "Rock texture, 20 cm (10 px) features"
family: rocks
seed: 182
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.0, 0.25]
  feature_m: 0.2
