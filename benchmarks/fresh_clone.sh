#!/usr/bin/env bash
# The README's full-study command from a fresh clone, timed. Writes
# <clone>/results/benchmarks/fresh_clone.json, which readme_tables.py's `cost` table reads:
#   bash benchmarks/fresh_clone.sh [repository]     (prints the clone's path)
# Run it on an otherwise idle machine; the file records the load average before it began.
set -euo pipefail
src=$(cd "${1:-.}" && pwd)
d=$(mktemp -d)
git clone -q "$src" "$d/fresh"
cd "$d/fresh"
load=$(cut -d' ' -f1 /proc/loadavg)
s=$(date +%s)
python3.11 -m venv .venv && .venv/bin/pip install -q -e . >install.log 2>&1
m=$(date +%s)
.venv/bin/snakemake --cores all >study.log 2>&1
e=$(date +%s)
.venv/bin/python benchmarks/fresh_clone_record.py --install-s $((m - s)) --study-s $((e - m)) \
  --load-before "$load"
echo "$d/fresh"
