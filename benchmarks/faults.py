"""Fault injection: kill -9 the small study in every stage, recover as the README says,
and check that nothing that looks complete is corrupt and the result is unchanged.

For each trial, in a fresh copy of the project: start the small study, SIGKILL its whole
process group while a job of the kill's target stage runs (a random 0-3 s after Snakemake
starts it), `snakemake --unlock`, start it again, and repeat until a run finishes (at
most --kills kills per trial). The target stages go round the study's rules (from a dry
run's job stats, about DAG order; the first one drawn by --seed), so that --trials x
--kills kills cover every stage; a target whose jobs never start in that run (already
done) is reported as not hit, and that run finishes unkilled.
Then every output is read back (MCAP, Parquet with page checksums, .npy with its SHA-256
trailer, JSON, CSV, PNG and GIF, model files through the package's own readers), stale
temporaries are counted, the MLflow store is checked (no run left RUNNING, no duplicate
runs, no metric logged twice) and the evaluation summary is compared with an
uninterrupted run's.

    .venv/bin/python benchmarks/faults.py [--trials 10] [--kills 2] [--seed 0]
        [--mode stage|time] [--stages train,evaluate] [--readme README.md]

With --readme, the table of the run goes between `<!-- table:faults -->` and
`<!-- /table:faults -->` in that file (nothing else changes).

`--trials 10 --kills 3`: 30 kills, one in each of the small study's 30 rules (about
10 x 8 minutes on 2 cores); `--trials 10 --kills 2`: 20 kills in 20 of them.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

from readme_tables import put_file  # noqa: E402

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


STAGE_LINE = re.compile(r"^\s*(?:local)?rule (\w+):")


def _stages(work: Path) -> list[str]:
    """The study's rules in a dry run's job-stats order (DAG order), without `all`."""
    res = _snakemake(work, "-n", "--cores", "2", "--configfile", SMALL)
    assert res.returncode == 0, res.stderr[-3000:]
    out = (res.stdout + res.stderr).splitlines()
    start = next(i for i, ln in enumerate(out) if ln.startswith("job ") and "count" in ln)
    names = []
    for ln in out[start + 2 :]:
        parts = ln.split()
        if len(parts) != 2 or parts[0] in ("all", "total"):
            if parts and parts[0] == "total":
                break
            continue
        names.append(parts[0])
    return names


def _run_killed(
    work: Path, delay_s: float, stage: str | None, rng: random.Random
) -> tuple[bool, str | None]:
    """Start the study; kill it while a job of `stage` runs (or after delay_s when no
    stage is given or its jobs never start). (finished before the kill, what was hit)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", "--cores", "2", "--configfile", SMALL],
        cwd=work,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    lines: queue.Queue[str | None] = queue.Queue()

    def pump() -> None:  # keep reading: a full pipe would stall Snakemake
        for ln in proc.stderr:
            lines.put(ln)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    t0, hit, eof = time.monotonic(), None, False
    while proc.poll() is None or not eof:
        left = delay_s - (time.monotonic() - t0)
        if stage is None and left <= 0:
            hit = "time"
            break
        try:
            ln = lines.get(timeout=0.2 if stage else max(0.01, min(0.2, left)))
        except queue.Empty:
            continue
        if ln is None:
            eof = True
            continue
        m = STAGE_LINE.match(ln)
        if stage and m and m.group(1) == stage:
            time.sleep(rng.uniform(0.0, 3.0))  # somewhere inside the job
            hit = stage
            break
    if proc.poll() is not None and hit is None:
        proc.wait()
        return proc.returncode == 0, None
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # A job ends on its own within the random wait sometimes: still a kill of the run.
    return False, hit


def _read_back(results: Path) -> list[str]:
    """Every output read with the package's readers; returns the files that failed."""
    import pandas as pd
    from PIL import Image

    from krocktrav.data.poses import LogError, read_mcap
    from krocktrav.files import read_json, read_npy, read_parquet
    from krocktrav.learn import predictor
    from krocktrav.nav.figures import _episodes

    bad = []
    for f in sorted(results.rglob("*")):
        if not f.is_file() or "logs" in f.parts or "benchmarks" in f.parts:
            continue
        try:
            if f.suffix == ".mcap":
                try:
                    read_mcap(f)
                except LogError as e:
                    # A navigation job whose every pair was refused walks nothing: its
                    # MCAP has all its metadata records, "episodes" empty, and no poses.
                    if "holds no" not in str(e) or _episodes(f):
                        raise
            elif f.suffix == ".parquet":
                read_parquet(f)
            elif f.suffix == ".npy":
                read_npy(f)
            elif f.suffix == ".json":
                read_json(f)
            elif f.suffix == ".pt":
                predictor.load(f)
            elif f.suffix == ".csv":
                pd.read_csv(f)
            elif f.suffix in (".png", ".gif"):
                with Image.open(f) as im:
                    im.verify()  # PNG chunk CRCs, GIF structure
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
    ap.add_argument("--kills", type=int, default=2, help="most kills per trial")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--mode",
        choices=["stage", "time"],
        default="stage",
        help="stage: kill inside a job of each stage in turn; time: at a random moment",
    )
    ap.add_argument("--stages", help="comma-separated rules to kill in (default: all)")
    ap.add_argument("--readme", help="Markdown file whose faults table to rewrite")
    a = ap.parse_args()
    if a.trials < 1 or a.kills < 0:
        ap.error("--trials must be >= 1 and --kills >= 0")
    rng = random.Random(a.seed)
    tmp = Path(tempfile.mkdtemp(prefix="krock-faults-"))

    ref = copy_project(tmp / "reference")
    stages = a.stages.split(",") if a.stages else _stages(ref)
    t0 = time.monotonic()
    res = _snakemake(ref, "--cores", "2", "--configfile", SMALL)
    assert res.returncode == 0, res.stderr[-3000:]
    full_s = time.monotonic() - t0
    reference = (ref / RESULTS / "evaluation/summary.csv").read_text()
    print(f"uninterrupted small study: {full_s:.0f} s; stages: {', '.join(stages)}")

    rows, hits, turn = [], Counter(), rng.randrange(len(stages))
    for trial in range(a.trials):
        work = copy_project(tmp / f"trial{trial}")
        # This trial's targets, in DAG order: a later stage after an earlier one's kill.
        targets = sorted(
            (stages[(turn + k) % len(stages)] for k in range(a.kills)), key=stages.index
        )
        turn += a.kills
        kills, done, failures, hit_here = 0, False, [], []
        while not done:
            if kills < a.kills:
                stage = targets[kills] if a.mode == "stage" else None
                delay = rng.uniform(2.0, full_s)
                done, hit = _run_killed(work, delay, stage, rng)
                if not done:
                    kills += 1
                    hit_here.append(hit or "end")
                    hits[hit or "end"] += 1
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
                "killed_in": hit_here,
                "recovered": done,
                "corrupt_outputs": len(bad),
                "stale_parts": parts,
                **store,
                "summary_equal": same,
                "details": bad + failures,
            }
        )
        print(json.dumps(rows[-1]), flush=True)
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
    missed = [st for st in stages if not hits[st]] if a.mode == "stage" else []
    print(f"kills by stage: {dict(hits)}; stages not hit: {missed or 'none'}")
    print(f"(work folders under {tmp})")
    if a.readme:
        cmd = " ".join(["benchmarks/faults.py", *sys.argv[1:]])
        put_file(a.readme, "faults", table(rows, hits, stages, cmd))


def table(rows: list[dict], hits: Counter, stages: list[str], cmd: str) -> str:
    """The run as Markdown: one row per trial, then the totals and the rules hit."""
    out = [
        f"`{cmd}` on {time.strftime('%Y-%m-%d')}: each trial kills (`kill -9` of the whole "
        "process group) the small study inside a job of the rules listed, unlocks and "
        "restarts it until it finishes, then reads every output back.",
        "",
        "| trial | killed in | recovered | corrupt outputs | stale .part | runs RUNNING "
        "| duplicate runs | metrics twice | summary equal |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    keys = ["corrupt_outputs", "stale_parts", "running", "duplicate_runs", "metrics_twice"]
    for r in rows:
        cells = [str(r["trial"]), ", ".join(r["killed_in"]) or "-", str(r["recovered"])]
        cells += [str(r.get(k, "-")) for k in keys] + [str(r["summary_equal"])]
        out.append("| " + " | ".join(cells) + " |")
    tot = [str(sum(r.get(k, 0) for r in rows)) for k in keys]
    kills = sum(r["kills"] for r in rows)
    out.append(
        f"| all: {kills} kills | {len([s for s in stages if hits[s]])} of {len(stages)} "
        f"rules | {sum(r['recovered'] for r in rows)} of {len(rows)} | "
        + " | ".join(tot)
        + f" | {sum(r['summary_equal'] for r in rows)} of {len(rows)} |"
    )
    return "\n".join(out)


if __name__ == "__main__":
    main()
