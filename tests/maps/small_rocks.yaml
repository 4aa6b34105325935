# Not in the small config's roles: tests add it as a test map to a finished study.
family: rocks
size_m: [5.0, 5.0]
resolution_m: 0.02
seed: 11
params: {height_m: [0.02, 0.12], feature_m: 0.15}
