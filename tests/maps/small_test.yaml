family: bumps
size_m: [5.0, 6.0]
resolution_m: 0.02
seed: 7
params: {height_m: [0.05, 0.35], period_m: 1.0}
