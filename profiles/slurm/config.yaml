# SLURM: `snakemake --workflow-profile profiles/slurm` (it replaces profiles/default).
# Needs snakemake-executor-plugin-slurm (pip install -e ".[slurm]"); docs/cluster.md.
executor: slurm
# At most this many SLURM jobs queued or running at once.
jobs: 100
# In cluster mode `cores` caps the CPUs of one SLURM job (a group job included): 2 fits
# any node; raise it to your nodes' size to run more of a group's jobs side by side.
cores: 2
rerun-incomplete: true
keep-going: true
printshellcmds: false
# Outputs written on a node can take a while to show up on a shared filesystem.
latency-wait: 60
# The first status poll comes this long after a submission; later polls back off by 10 s
# while nothing finishes. Our jobs take minutes: 20 s costs little and spares sacct.
slurm-init-seconds-before-status-checks: 20
# Partition and account: the one place they are set (the local test cluster's names,
# scripts/slurm/cluster.sh). Rules declare only threads, mem_mb and runtime (minutes).
default-resources:
  slurm_partition: debug
  slurm_account: krock
  mem_mb: 1000
  runtime: 15
# Job granularity: rules of one group that are connected in the DAG run as one SLURM job
# (a nested Snakemake runs them), and group-components lets one job span that many
# connected pieces. Each SLURM job costs a nested Snakemake start and an srun step
# (docs/cluster.md measures it), so small jobs are bundled:
#   sim:  one map's terrain and, for each seed, simulate -> poses; 2 maps a job
#   prep: calibrate + every map's advancement and patches + dataset and test sets (all
#         connected: each advancement job reads the calibration), mlflow_init riding along
#   oracle: the re-simulations of the test maps' poses (data.oracle), 4 maps a job
#   post: select + learning curve + every evaluation, with the contact sheet and the drops summary
#   navprep: a map's start/goal pairs and terrain-only maps (seconds), 10 maps a job
#   tune: the tuning walks on the training maps and the thresholds chosen on them
#   navigate: a test map's walks, one method each (and its ground-truth maps), 3 a job
#   plan: the navigation summary and figures
# Training stays one SLURM job per sweep point: each is minutes and they run in parallel.
# A new small rule belongs in one of these groups (or it costs a SLURM job of its own).
group-components:
  sim: 2
  prep: 5
  post: 5
  oracle: 4
  navprep: 10
  navigate: 3
# Training is CPU-only today; once it uses CUDA ask for a GPU here, e.g.
# set-resources:
#   train:
#     gpu: 1
