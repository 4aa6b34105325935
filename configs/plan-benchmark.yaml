# The navigation benchmark at full size, with the oracle, on top of the study's config:
#   snakemake plan_all --configfile config.yaml configs/plan-benchmark.yaml
# (on SLURM: add --workflow-profile profiles/slurm; docs/cluster.md). Every test map, 30
# seeded start/goal pairs each, every method; the thresholds chosen on twice the default's
# training pairs. The costly part is the ground-truth maps of `truth` (the simulator's own
# maps: about 11 CPU minutes per 10 x 10 m map, docs/planning.md); each walk is under a
# CPU second. Drop `truth` from the methods to skip them.
plan:
  maps: ["*"]
  pairs_per_map: 30
  methods: [network, network_open, terrain, terrain_open, truth, straight]
  truth: {stride_m: 0.5, headings: 8}
  tune: {maps: ["train_*"], pairs_per_map: 10, failure_m: [5.0, 10.0, 20.0, 40.0]}
