# Conda environment for the learning rules (mlflow_init, train, select, evaluate, evaluation_summary, travmap, ship_model) (snakemake --sdm conda).
# It lists only what those rules' commands import (tests/test_envs.py checks it, and that
# the pins equal pyproject.toml's). The package itself is installed without its
# dependencies by learning.post-deploy.sh. Untested here: our machines have no conda.
name: krocktrav-learning
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - numpy==2.4.6
      - pandas==3.1.2
      - pyarrow==26.0.1
      - mlflow==3.18.0
      - scikit-learn==1.9.1
      - scikit-image==0.26.0
      - skops==0.16.0
      - scipy==1.17.1
      - matplotlib==3.11.2
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - opencv-python-headless==5.1.0.95
      - pybullet==3.2.7
      - rasterio==1.4.4
