"""Record a timed fresh-clone study (benchmarks/fresh_clone.sh) in
results/benchmarks/fresh_clone.json: install and study seconds, date, commit, cores and
the load average before it began."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
from pathlib import Path

from krocktrav.files import write_json


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--install-s", type=int, required=True)
    p.add_argument("--study-s", type=int, required=True)
    p.add_argument("--load-before", required=True)
    p.add_argument("--results", default="results")
    p.add_argument("--date", default=datetime.date.today().isoformat())
    a = p.parse_args()
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
    ).stdout.strip()
    out = Path(a.results) / "benchmarks/fresh_clone.json"
    rec = {
        "install_s": a.install_s,
        "study_s": a.study_s,
        "date": a.date,
        "commit": commit,
        "cpus": os.cpu_count(),
        "load_before": a.load_before,
    }
    write_json(out, rec)
    print(json.dumps(rec))


if __name__ == "__main__":
    main()
