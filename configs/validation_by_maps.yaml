# Validation by held-out training maps, laid over config.yaml:
#   .venv/bin/snakemake --cores all --configfile configs/validation_by_maps.yaml
# Four training maps (one each of bumps, rocks, steps and bars, about 14% of the training
# runs) are held out whole: selection then rewards generalising to unseen terrain, not
# remembering the training maps' runs. Results go to their own folder, so both studies can
# be compared (evaluation/models.csv, mean test AUC) without rerunning the other.
results: results/validation_by_maps
maps:
  validation: [train_bumps_06, train_rocks_06, train_steps_03, train_bars_03]
dataset:
  validation_by: maps
