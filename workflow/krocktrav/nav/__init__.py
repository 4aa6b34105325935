"""Navigation on the oriented traversability maps: plan (lattice), walk the plan in the
simulator with replanning (walk), the benchmark's pairs and summary (bench), parameters
chosen on training maps (tune), figures and MLflow records.

Floors: it reads the maps that `krocktrav.use` writes (`use.oriented_maps`) and walks
the robot of `krocktrav.sim`; nothing below imports it."""
