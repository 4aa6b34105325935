# The planning benchmark at full size, on top of the study's config:
#   snakemake plan_all --configfile config.yaml configs/plan-benchmark.yaml
# Every test map, 20 seeded start/goal pairs each, four methods. About 2 CPU-seconds per
# trial on the 2-core machine (3 methods x 12 maps x 20 pairs: about 25 CPU minutes), plus
# the ground-truth maps, the costly part: about 11 CPU minutes per 10 x 10 m map
# (docs/planning.md). Drop `truth` from the methods to skip them.
plan:
  maps: ["*"]
  pairs_per_map: 20
  methods: [network, straight, terrain, truth]
  truth: {stride_m: 0.5, headings: 8}
