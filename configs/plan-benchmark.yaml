# The planning benchmark at full size, on top of the study's config:
#   snakemake plan_all --configfile config.yaml configs/plan-benchmark.yaml
# Every test map with hard ground, 20 seeded start/goal pairs each, four methods. About
# 3 CPU-seconds per trial on the 2-core machine (3 methods x 12 maps x 20 pairs: ~40 CPU-
# minutes) plus the ground-truth maps, the costly part (docs/planning.md): drop `truth`
# from the methods to skip them.
plan:
  maps: ["*"]
  pairs_per_map: 20
  methods: [network, straight, terrain, truth]
  truth: {stride_m: 0.5, headings: 8}
