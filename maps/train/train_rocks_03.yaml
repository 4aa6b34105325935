# Rock texture, 50 cm (25 px) features
description: "Rock texture, 50 cm (25 px) features"
family: rocks
seed: 183
size_m: [10, 10]
resolution_m: 0.02
params:
  height_m: [0.05, 0.4]
  feature_m: 0.5
