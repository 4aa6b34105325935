description: "Probe for the small study: a 2 cm and a 30 cm wall right ahead of the start pose"
family: probe
seed: 0
size_m: [4.8, 3.0]
resolution_m: 0.02
params:
  obstacle: wall
  magnitude: [0.02, 0.30]
  columns: 2
  distance_m: 0.0
