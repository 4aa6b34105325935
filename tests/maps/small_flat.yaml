# Small maps for the test config: a few metres, so the whole DAG runs in minutes.
family: flat
size_m: [6.0, 5.0]
resolution_m: 0.02
seed: 0
