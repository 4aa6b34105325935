# A user's scan: 16-bit PNG, 2 cm/px, black = no data (a frame and a hole). The small
# config's apply map: terrain and traversability maps only, no simulation.
description: "scan with a no-data frame and a hole"
family: import
seed: 0
resolution_m: 0.02
params: {file: small_dem.png, file_resolution_m: 0.02, height_scale_m: 1.0, nodata: 0}
