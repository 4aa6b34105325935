# Conda environment for the learning rules (snakemake --sdm conda).
# Pins equal pyproject.toml's (tests/test_envs.py checks it).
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
      - matplotlib==3.11.2
      - pyyaml==6.0.4
      - jsonschema==4.26.0
      - scikit-learn==1.9.1
      - scikit-image==0.26.0
      - skops==0.16.0
      - scipy==1.17.1
      # The package itself (its CLI is what every rule calls).
      - -e ..
