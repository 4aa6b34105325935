description: "Probe: a ramp up of slope s (0-33 deg) 0.2 m ahead of the start pose"
family: probe
seed: 0
size_m: [25.2, 3.0]
resolution_m: 0.02
params:
  obstacle: ramp
  magnitude: [0.0, 33.0]
  columns: 12
  distance_m: 0.2
  ramp_length_m: 1.0
