"""From logs to labelled data: pose tables, advancement, calibration, patches, datasets."""
