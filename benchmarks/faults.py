"""Fault injection: kill -9 the small study at random moments, recover as the README says,
and check that nothing that looks complete is corrupt and the result is unchanged.

For each trial, in a fresh copy of the project: start the small study, SIGKILL its whole
process group after a random delay, `snakemake --unlock`, start it again, and repeat
until a run finishes (at most --kills kills per trial). Then every output is read back
(MCAP, Parquet with page checksums, .npy, JSON, model files through the package's own
readers), stale temporaries are counted, the MLflow store is checked (no run left
RUNNING, no duplicate runs, no metric logged twice) and the evaluation summary is compared
with an uninterrupted run's.

    .venv/bin/python benchmarks/faults.py [--trials 10] [--kills 3] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from conftest import copy_project  # noqa: E402

SMALL = "tests/configs/small.yaml"
RESULTS = "results/small"


def _snakemake(work: Path, *args: str, timeout: float = 1800) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def _run_killed(work: Path, delay_s: float) -> bool:
    """Start the study, kill it after delay_s; True if it finished before the kill."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", "--cores", "2", "--configfile", SMALL],
        cwd=work,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        proc.wait(timeout=delay_s)
        return proc.returncode == 0
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return False


def _read_back(results: Path) -> list[str]:
    """Every output read with the package's readers; returns the files that failed."""
    from krocktrav.data.poses import read_mcap
    from krocktrav.io import read_json, read_npy, read_parquet
    from krocktrav.learn import predictor

    bad = []
    for f in sorted(results.rglob("*")):
        if not f.is_file() or "logs" in f.parts or "benchmarks" in f.parts:
            continue
        try:
            if f.suffix == ".mcap":
                read_mcap(f)
            elif f.suffix == ".parquet":
                read_parquet(f)
            elif f.suffix == ".npy":
                read_npy(f)
            elif f.suffix == ".json":
                read_json(f)
            elif f.suffix == ".pt":
                predictor.load(f)
        except Exception as e:  # noqa: BLE001 - any failure is a finding
            bad.append(f"{f.relative_to(results)}: {type(e).__name__}: {e}")
    return bad


def _store(results: Path) -> dict:
    """Runs left RUNNING, duplicate finished runs per parent, metric steps logged twice."""
    import sqlite3

    db = results / "mlflow.db"
    if not db.exists():
        return {"store": "missing"}
    con = sqlite3.connect(db)
    try:
        status = Counter(s for (s,) in con.execute("select status from runs"))
        # A job killed and rerun leaves one KILLED run beside the FINISHED one; a duplicate
        # is two FINISHED runs of one name under one parent.
        names = Counter(
            (p or "", n)
            for n, p in con.execute(
                "select r.name, t.value from runs r left join tags t "
                "on t.run_uuid = r.run_uuid and t.key = 'mlflow.parentRunId' "
                "where r.status = 'FINISHED' and r.lifecycle_stage = 'active'"
            )
        )
        twice = con.execute(
            "select count(*) from (select run_uuid, key, step from metrics "
            "group by run_uuid, key, step having count(*) > 1)"
        ).fetchone()[0]
    finally:
        con.close()
    return {
        "running": status.get("RUNNING", 0),
        "duplicate_runs": sum(c - 1 for c in names.values() if c > 1),
        "metrics_twice": int(twice),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--kills", type=int, default=3, help="most kills per trial")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    tmp = Path(tempfile.mkdtemp(prefix="krock-faults-"))

    ref = copy_project(tmp / "reference")
    t0 = time.monotonic()
    res = _snakemake(ref, "--cores", "2", "--configfile", SMALL)
    assert res.returncode == 0, res.stderr[-3000:]
    full_s = time.monotonic() - t0
    reference = (ref / RESULTS / "evaluation/summary.csv").read_text()
    print(f"uninterrupted small study: {full_s:.0f} s")

    rows = []
    for trial in range(a.trials):
        work = copy_project(tmp / f"trial{trial}")
        kills, done, failures = 0, False, []
        while not done:
            if kills < a.kills:
                delay = rng.uniform(2.0, full_s)
                done = _run_killed(work, delay)
                kills += 0 if done else 1
            else:
                r = _snakemake(work, "--cores", "2", "--configfile", SMALL)
                done = r.returncode == 0
                if not done:
                    failures.append(r.stderr[-2000:])
                    break
            if not done:
                unlock = _snakemake(work, "--unlock", "--configfile", SMALL)
                if unlock.returncode != 0:
                    failures.append("unlock: " + unlock.stderr[-1000:])
                    break
        results = work / RESULTS
        bad = _read_back(results) if done else []
        parts = len(list(results.rglob("*.part"))) + len(list(results.rglob(".*.part")))
        store = _store(results) if done else {}
        same = done and (results / "evaluation/summary.csv").read_text() == reference
        rows.append(
            {
                "trial": trial,
                "kills": kills,
                "recovered": done,
                "corrupt_outputs": len(bad),
                "stale_parts": parts,
                **store,
                "summary_equal": same,
                "details": bad + failures,
            }
        )
        print(json.dumps(rows[-1]))
    keys = ["kills", "corrupt_outputs", "stale_parts", "running", "duplicate_runs", "metrics_twice"]
    total = {k: sum(r.get(k, 0) for r in rows) for k in keys}
    print(
        f"\n{len(rows)} trials, {total['kills']} kills: "
        f"{sum(not r['recovered'] for r in rows)} unrecovered, "
        f"{total['corrupt_outputs']} corrupt outputs, {total['stale_parts']} stale .part files, "
        f"{total['running']} runs left RUNNING, {total['duplicate_runs']} duplicate runs, "
        f"{total['metrics_twice']} metrics logged twice, "
        f"{sum(not r['summary_equal'] for r in rows)} summaries differing from the reference"
    )
    print(f"(work folders under {tmp})")


if __name__ == "__main__":
    main()
