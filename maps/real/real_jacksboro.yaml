# Real terrain: the USGS 3-arc-second DEM of the Jacksboro fault (Tennessee) that
# matplotlib ships as sample data (344 x 403 cells, elevations 236-1076 m).
# Cells are 3" x 3": 92.67 m north-south, 74.39 m east-west at 36.59 N
# (111,200 m per degree, times cos(latitude) for longitude; matplotlib's own example).
# Robot scale: 1:2000 in all three axes (isotropic, so slopes are the real ones:
# median 13 deg, 90th percentile 23 deg, max 36 deg). The 29.98 x 31.88 km DEM becomes
# a 14.94 x 15.88 m map with 0.42 m of relief, resampled bicubically to 0.02 m/px
# (748 x 795 samples); one metre of map is 2 km of Tennessee.
description: "USGS Jacksboro fault DEM at 1:2000"
family: import
seed: 0
resolution_m: 0.02
params:
  file: "matplotlib:jacksboro_fault_dem.npz"
  key: elevation
  file_resolution_m: [74.39, 92.67]
  horizontal_scale: 0.0005
  vertical_scale: 0.0005
  subtract_min: true
  row0: north
