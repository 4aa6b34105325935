family: bumps
size_m: [7.0, 7.0]
resolution_m: 0.02
seed: 7
params: {height_m: [0.05, 0.35], period_m: 0.8}
