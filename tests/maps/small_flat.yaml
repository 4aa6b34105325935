# Small maps for the test config: a few metres, so the whole DAG runs in minutes.
family: flat
size_m: [10.0, 8.0]  # room for 8 s of straight walking from any spawn
resolution_m: 0.02
seed: 0
