# Conda environment for the navigation rules (plan_pairs, terrain_maps, truth_maps, plan_tune_walks, plan_tune, navigate, plan_summary, plan_figure, plan_gif) (snakemake --sdm conda).
# It lists only what those rules' commands import (tests/test_envs.py checks it, and that
# the pins equal pyproject.toml's). The package itself is installed without its
# dependencies by planning.post-deploy.sh. Untested here: our machines have no conda.
name: krocktrav-planning
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - pybullet==3.2.7
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - pyarrow==26.0.1
      - mcap==1.6.0
      - mcap-protobuf-support==0.6.0
      - foxglove-sdk==0.30.3
      - opencv-python-headless==5.1.0.95
      - matplotlib==3.11.2
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - mlflow==3.18.0
      - scikit-learn==1.9.1
      - skops==0.16.0
      - torch==2.13.0
