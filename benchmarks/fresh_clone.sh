#!/usr/bin/env bash
# The README's full-study command from a fresh clone, timed; then, in the same clone, the
# small config (tests/configs/small.yaml); then the README's test command (.ci/run, as CI
# runs it) in a second fresh clone. Writes <clone>/results/benchmarks/fresh_clone.json,
# which readme_tables.py's `cost` table reads:
#   bash benchmarks/fresh_clone.sh [repository]     (prints the clone's path)
#   KROCK_FRESH_TESTS=0 bash benchmarks/fresh_clone.sh    (the study and small config only)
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
# `times`' second line: the CPU of this shell's finished children (Snakemake, and through
# it every job); its growth over the study is the study's whole CPU. Run in this shell
# (a redirect, not $(...): a subshell would report its own children, none).
times >"$d/times_before"
# Snakemake's own CPU (without its jobs) goes to snakemake_cpu when it exits.
.venv/bin/python benchmarks/own_cpu.py "$d/snakemake_cpu" .venv/bin/snakemake --cores all \
    >study.log 2>&1
times >"$d/times_after"
before=$(tail -1 "$d/times_before")
after=$(tail -1 "$d/times_after")
e=$(date +%s)
args=(--install-s $((m - s)) --study-s $((e - m)) --load-before "$load")
args+=(--cpu-before "$before" --cpu-after "$after" --snakemake-cpu-s "$(cat "$d/snakemake_cpu")")
# The jobs' start-up floor at once, while the machine runs as fast as it ran the study (its
# speed drifts: the same imports cost up to 1.7x more in one hour than in another).
.venv/bin/python benchmarks/stage_cost.py --results results --startups 3 \
    --startup-json "$d/startup.json"
args+=(--startup-json "$d/startup.json")
if .venv/bin/snakemake --cores all --configfile tests/configs/small.yaml >small.log 2>&1; then
    small_jobs=$(grep -oE '[0-9]+ of [0-9]+ steps \(100%\) done' small.log | tail -1)
    args+=(--small-s $(($(date +%s) - e)) --small-jobs "${small_jobs%% *}")
fi
if [[ ${KROCK_FRESH_TESTS:-1} != 0 ]]; then
    git clone -q "$src" "$d/tests"
    t0=$(date +%s)
    rc=0
    (cd "$d/tests" && CI=true bash .ci/run >"$d/tests.log" 2>&1) || rc=$?
    args+=(--tests-s $(($(date +%s) - t0)) --tests-rc "$rc")
    args+=(--tests-commit "$(git -C "$d/tests" rev-parse --short HEAD)")
    args+=(--tests-line "$(grep -E '^=+ .*(passed|failed|error)' "$d/tests.log" | tail -1)")
fi
.venv/bin/python benchmarks/fresh_clone_record.py "${args[@]}"
echo "$d/fresh"
