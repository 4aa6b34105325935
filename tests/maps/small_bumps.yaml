family: bumps
size_m: [6.0, 5.0]
resolution_m: 0.02
seed: 1
params: {height_m: [0.05, 0.35], period_m: 0.8}
