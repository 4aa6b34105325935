# Local runs: picked up automatically by `snakemake` in this folder.
cores: all
rerun-incomplete: true
printshellcmds: false
keep-going: false
