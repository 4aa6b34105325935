# Conda environment for the terrain rules (snakemake --sdm conda).
# Pins equal pyproject.toml's (tests/test_envs.py checks it).
name: krocktrav-terrain
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - opencv-python-headless==5.1.0.95
      - pyyaml==6.0.4
      - matplotlib==3.11.2
      - jsonschema==4.26.0
      - tifffile==2026.3.3
      # The package itself (its CLI is what every rule calls).
      - -e ..
