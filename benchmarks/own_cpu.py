"""Run a Python console script in this process and record the CPU seconds it used itself
(user + system of every thread, its child processes excluded) when it exits:

    python benchmarks/own_cpu.py OUT .venv/bin/snakemake --cores all

benchmarks/fresh_clone.sh runs the study's Snakemake this way: bash's `times` gives the
study's whole CPU, this file Snakemake's own share of it (scheduling, and its benchmark
monitor, which samples each running job's processes every half second).
"""

from __future__ import annotations

import atexit
import resource
import runpy
import sys
from pathlib import Path


def _write(out: Path) -> None:
    r = resource.getrusage(resource.RUSAGE_SELF)
    out.write_text(f"{r.ru_utime + r.ru_stime:.2f}\n")


def main() -> None:
    if len(sys.argv) < 3:
        sys.exit("usage: own_cpu.py OUT SCRIPT [ARG ...]")
    out, script = Path(sys.argv[1]), sys.argv[2]
    atexit.register(_write, out)
    sys.argv = sys.argv[2:]
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main()
