#!/usr/bin/env bash
# Snakemake runs this inside the new env, from the workflow's working directory (the
# project root): the package's CLI, without pulling every stage's dependencies.
set -euo pipefail
python -m pip install --no-deps -e .
