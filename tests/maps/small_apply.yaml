# Not in the small config's roles: tests add it as an apply map (maps only, no simulation).
family: steps
size_m: [3.0, 2.5]
resolution_m: 0.02
seed: 12
params: {step_m: [0.02, 0.15], period_m: 1.0}
