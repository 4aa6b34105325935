description: "Probe: a trench 30 cm deep of width w (2-46 cm) 0.2 m ahead of the start pose"
family: probe
seed: 0
size_m: [25.2, 3.0]
resolution_m: 0.02
params:
  obstacle: trench
  magnitude: [0.02, 0.46]
  columns: 12
  distance_m: 0.2
  depth_m: 0.3
