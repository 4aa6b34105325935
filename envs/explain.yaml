# Conda environment for the explanation and report rules (explain, probe, probe_agreement, robot_walk) (snakemake --sdm conda).
# It lists only what those rules' commands import (tests/test_envs.py checks it, and that
# the pins equal pyproject.toml's). The package itself is installed without its
# dependencies by explain.post-deploy.sh. Untested here: our machines have no conda.
name: krocktrav-explain
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - captum==0.9.0
      - pybullet==3.2.7
      - numpy==2.4.6
      - pandas==3.1.2
      - pyarrow==26.0.1
      - opencv-python-headless==5.1.0.95
      - matplotlib==3.11.2
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - foxglove-sdk==0.30.3
      - scikit-learn==1.9.1
      - skops==0.16.0
