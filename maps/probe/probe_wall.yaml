description: "Probe: a wall of height h (2-30 cm, columns) at distance d (0-1 m, rows) ahead of the start pose"
family: probe
seed: 0
size_m: [20.4, 12.0]
resolution_m: 0.02
params:
  obstacle: wall
  magnitude: [0.02, 0.30]
  columns: 8
  distance_m: [0.0, 1.0]
  rows: 6
  thickness_m: 0.1
