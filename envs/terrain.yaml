# Conda environment for the terrain rules (terrain, contact_sheet) (snakemake --sdm conda).
# It lists only what those rules' commands import (tests/test_envs.py checks it, and that
# the pins equal pyproject.toml's). The package itself is installed without its
# dependencies by terrain.post-deploy.sh. Untested here: our machines have no conda.
name: krocktrav-terrain
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - pyarrow==26.0.1
      - opencv-python-headless==5.1.0.95
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - tifffile==2026.3.3
      - matplotlib==3.11.2
