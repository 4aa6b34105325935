description: "Probe: a step down of height h (2-24 cm) 0.2 m ahead of the start pose"
family: probe
seed: 0
size_m: [25.2, 3.0]
resolution_m: 0.02
params:
  obstacle: step_down
  magnitude: [0.02, 0.24]
  columns: 12
  distance_m: 0.2
