# Validation by held-out training maps, laid over config.yaml:
#   .venv/bin/snakemake --cores all --configfile configs/validation_by_maps.yaml
# Four training maps (one each of bumps, rocks, steps and bars, about 14% of the training
# runs) are held out whole: selection then rewards generalising to unseen terrain, not
# remembering the training maps' runs. Results go to their own folder, so both studies can
# be compared (evaluation/models.csv, mean test AUC) without rerunning the other. To reuse
# the default campaign (40 jobs: dataset and card, sweep, selection, evaluation), copy it
# over first and ask for the evaluation and the card only:
#   mkdir -p results/validation_by_maps
#   cp -a results/terrain results/sim results/poses results/advancement results/patches \
#     results/calibration.json results/footprint.json results/validation_by_maps/
#   .venv/bin/snakemake results/validation_by_maps/evaluation/models.csv \
#     results/validation_by_maps/dataset/card.json --cores all \
#     --configfile configs/validation_by_maps.yaml
results: results/validation_by_maps
maps:
  validation: [train_bumps_06, train_rocks_06, train_steps_03, train_bars_03]
dataset:
  validation_by: maps
