family: steps
size_m: [6.0, 5.0]
resolution_m: 0.025
seed: 2
params: {step_m: [0.03, 0.25], period_m: 1.5}
