# Conda environment for the simulation rules (simulate, poses, advancement, calibrate, drops_summary, patches) (snakemake --sdm conda).
# It lists only what those rules' commands import (tests/test_envs.py checks it, and that
# the pins equal pyproject.toml's). The package itself is installed without its
# dependencies by simulation.post-deploy.sh. Untested here: our machines have no conda.
name: krocktrav-simulation
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - pybullet==3.2.7
      - numpy==2.4.6
      - pandas==3.1.2
      - pyarrow==26.0.1
      - mcap==1.6.0
      - mcap-protobuf-support==0.6.0
      - foxglove-sdk==0.30.3
      - opencv-python-headless==5.1.0.95
      - pyyaml==6.0.4
      - jsonschema==4.26.0
