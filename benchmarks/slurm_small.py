"""The small study's evaluation through SLURM against the same target run locally, on the
same machine in the same run: Snakemake jobs, the SLURM jobs they became (by group, from
sacct), and the wall time of each.

    python benchmarks/slurm_small.py [--docs docs/cluster.md]

Needs the local test cluster (scripts/slurm/cluster.sh; started here, timed, and stopped
afterwards if none runs) and the executor plugin (pip install -e ".[slurm]"); the SLURM
run logs to an MLflow tracking server, as docs/cluster.md sets one up. Each run is in
its own clone of the committed tree. With --docs the table goes between
`<!-- table:slurm_small -->` and its end marker. Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_tables import put_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SMALL = "tests/configs/small.yaml"
TARGET = "results/small/evaluation/summary.csv"
CLUSTER = "localcluster"  # scripts/slurm/cluster.sh's
UNITS = ("sim", "prep", "train", "post")
CLUSTER_SH = ROOT / "scripts/slurm/cluster.sh"


def cluster_problem() -> str | None:
    """Why the local test cluster cannot take the small study here, or None."""
    import importlib.util

    if importlib.util.find_spec("snakemake_executor_plugin_slurm") is None:
        return "snakemake-executor-plugin-slurm is not installed (pip install -e '.[slurm]')"
    for tool in ("sbatch", "sacct", "sacctmgr", "sinfo", "scontrol"):
        if shutil.which(tool) is None:
            return f"SLURM is not installed ({tool} not found): scripts/slurm/cluster.sh install"
    try:
        ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=20)
        nodes = subprocess.run(
            ["sinfo", "-h", "-N", "-o", "%T"], capture_output=True, text=True, timeout=20
        )
        acct = subprocess.run(
            ["sacctmgr", "-n", "list", "cluster"], capture_output=True, text=True, timeout=20
        )
    except subprocess.TimeoutExpired:
        return "SLURM does not answer: start it with scripts/slurm/cluster.sh start"
    if ping.returncode or "UP" not in ping.stdout:
        return "no SLURM cluster running: start one with scripts/slurm/cluster.sh start"
    # Never submit the small study to a real cluster (a login node running the tests).
    name = subprocess.run(
        ["scontrol", "show", "config"], capture_output=True, text=True, timeout=20
    ).stdout
    if not re.search(rf"^ClusterName\s*=\s*{CLUSTER}$", name, re.M):
        return f"the running SLURM cluster is not the local test cluster '{CLUSTER}'"
    if not re.search(r"^(idle|mixed|allocated)", nodes.stdout, re.M):
        return f"no usable SLURM node: {nodes.stdout.strip() or nodes.stderr.strip()}"
    if acct.returncode:
        return "SLURM has no accounting (slurmdbd): the executor polls sacct"
    return None


def sacct(job_ids: list[str]) -> dict[str, dict]:
    """sacct's record of each job (allocation lines only), by job id; slurmdbd may take a
    moment to record the last jobs, so it asks again briefly until all are COMPLETED."""
    fields = ["JobID", "JobName", "State", "Account", "Partition", "Comment", "ElapsedRaw"]
    rows: dict[str, dict] = {}
    for _ in range(20):
        res = subprocess.run(
            ["sacct", "-X", "-n", "-P", "-o", ",".join(fields), "-j", ",".join(job_ids)],
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
        rows = {
            r["JobID"]: r
            for r in (
                dict(zip(fields, line.split("|"), strict=True))
                for line in res.stdout.splitlines()
                if line
            )
        }
        if set(job_ids) <= set(rows) and all(rows[j]["State"] == "COMPLETED" for j in job_ids):
            break
        time.sleep(0.5)
    return rows


@contextlib.contextmanager
def tracking_server(folder: Path):
    """scripts/mlflow_server.sh on a free port; its URI. Stopped (by PID) afterwards."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = {
        **os.environ,
        "KROCK_MLFLOW_DIR": str(folder),
        "KROCK_MLFLOW_PORT": str(port),
        "KROCK_MLFLOW_BIN": os.path.join(os.path.dirname(sys.executable), "mlflow"),
    }
    script = str(ROOT / "scripts/mlflow_server.sh")
    res = subprocess.run([script, "start"], env=env, capture_output=True, text=True, timeout=150)
    if res.returncode:
        raise RuntimeError(f"{script} start failed: {res.stderr}")
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        subprocess.run([script, "stop"], env=env, capture_output=True, timeout=60, check=True)


def slurm_args(uri_config: str, target: str = TARGET) -> list[str]:
    """Snakemake's arguments for `target` of the small study (its evaluation by default)
    through the SLURM profile (`uri_config`: an overlay that sets mlflow.tracking_uri)."""
    return [
        target,
        "--workflow-profile",
        "profiles/slurm",
        "--executor",
        "slurm",
        "--configfile",
        SMALL,
        uri_config,
        "--slurm-init-seconds-before-status-checks",
        "1",
        # A job's end is seen within 2 s (default 10): a small study waits on the cluster.
        "--seconds-between-status-checks",
        "2",
    ]


def count(out: str) -> dict:
    """Snakemake jobs finished, SLURM jobs submitted, and the local rules of a run's log."""
    return {
        "finished": re.findall(r"Finished jobid: \d+ \(Rule: (\w+)\)", out),
        "slurm_ids": re.findall(r"has been submitted with SLURM jobid (\d+)", out),
        "local": set(re.findall(r"^localrule (\w+):", out, re.M)),
    }


def run_snakemake(work: Path, args: list[str], timeout: float) -> tuple[int | None, str]:
    """Snakemake in `work`: its exit status (None if it ran past `timeout`) and its output.
    On timeout SIGINT first, so that the SLURM executor cancels its jobs."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "snakemake", *args],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        return None, out
    return proc.returncode, out


def _snakemake(work: Path, args: list[str], timeout: float) -> tuple[float, str]:
    t0 = time.monotonic()
    rc, out = run_snakemake(work, args, timeout)
    wall = time.monotonic() - t0
    if rc != 0:
        why = f"ran past {timeout:.0f} s" if rc is None else f"exit status {rc}"
        raise RuntimeError(f"snakemake {' '.join(args)} in {work}: {why}\n{out[-4000:]}")
    return wall, out


def measure(tmp: Path, starts: dict[str, float]) -> dict:
    """Both runs in clones under `tmp`; `starts`: seconds each service took to start (it
    waited until each answered), the tracking server's added here."""
    load = float(Path("/proc/loadavg").read_text().split()[0])
    subprocess.run(["git", "clone", "-q", str(ROOT), str(tmp / "local")], check=True)
    local_s, out = _snakemake(tmp / "local", [TARGET, "--cores", "2", "--configfile", SMALL], 900)
    local_jobs = len(count(out)["finished"])
    subprocess.run(["git", "clone", "-q", str(ROOT), str(tmp / "slurm")], check=True)
    t0 = time.monotonic()
    with tracking_server(tmp / "mlflow-server") as uri:
        starts["tracking server"] = time.monotonic() - t0
        (tmp / "slurm/tracking.yaml").write_text(f"mlflow:\n  tracking_uri: {uri}\n")
        slurm_s, out = _snakemake(tmp / "slurm", slurm_args("tracking.yaml"), 900)
    c = count(out)
    rows = sacct(c["slurm_ids"])
    units: Counter = Counter()
    for r in rows.values():
        # The plugin's comment names each SLURM job: rule_<rule or group>[_<its rules>]
        # [_wildcards_...].
        name = r["Comment"].removeprefix("rule_").split("_wildcards_")[0]
        units[next((u for u in UNITS if name == u or name.startswith(f"{u}_")), name)] += 1
    return {
        "local_s": local_s,
        "local_jobs": local_jobs,
        "slurm_s": slurm_s,
        "snakemake_jobs": len(c["finished"]),
        "slurm_jobs": len(c["slurm_ids"]),
        "units": dict(units),
        "comments": sorted(r["Comment"] for r in rows.values()),
        "slurm_elapsed_s": sum(int(r["ElapsedRaw"] or 0) for r in rows.values()),
        "load_before": load,
        "starts_s": dict(starts),
    }


def table(m: dict) -> str:
    order = sorted(m["units"], key=lambda u: (UNITS.index(u) if u in UNITS else len(UNITS), u))
    units = ", ".join(f"{m['units'][u]} `{u}`" for u in order)
    return "\n".join(
        [
            "| run | Snakemake jobs | SLURM jobs | wall s |",
            "|---|---|---|---|",
            f"| local (`--cores 2`) | {m['local_jobs']} | - | {m['local_s']:.0f} |",
            f"| SLURM (`profiles/slurm`) | {m['snakemake_jobs']} | {m['slurm_jobs']} "
            f"({units}) | {m['slurm_s']:.0f} |",
            "",
            f"SLURM over local: {m['slurm_s'] / m['local_s']:.1f}x the wall time; the SLURM "
            f"jobs' own elapsed times sum to {m['slurm_elapsed_s']} s. The small config's "
            f"`{TARGET}` (`python benchmarks/slurm_small.py --docs docs/cluster.md`), both "
            f"runs on the single-node cluster's machine ({os.cpu_count()} cores), load "
            f"average {m['load_before']:.2f} before, on {datetime.date.today().isoformat()}.",
            "",
            "Start-up, once per session: "
            + "; ".join(f"{k} {v:.0f} s" for k, v in m["starts_s"].items())
            + " (each until it answers).",
        ]
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--docs", help="write the table into this Markdown file")
    p.add_argument("--json", help="also write the measures as JSON here")
    a = p.parse_args()
    started, starts = False, {}
    if (problem := cluster_problem()) and problem.startswith("no SLURM cluster running"):
        # The local test cluster, started (and stopped at the end) here, timed.
        t0 = time.monotonic()
        subprocess.run([str(CLUSTER_SH), "start"], check=True, capture_output=True, timeout=300)
        starts["SLURM cluster (scripts/slurm/cluster.sh start)"] = time.monotonic() - t0
        started, problem = True, cluster_problem()
    try:
        if problem:
            sys.exit(f"slurm_small: {problem}")
        with tempfile.TemporaryDirectory() as tmp:
            m = measure(Path(tmp), starts)
    finally:
        if started:
            subprocess.run([str(CLUSTER_SH), "stop"], check=True, capture_output=True, timeout=300)
    text = table(m)
    print(text)
    if a.json:
        Path(a.json).write_text(json.dumps(m, indent=1, sort_keys=True) + "\n")
    if a.docs:
        put_file(a.docs, "slurm_small", text)


if __name__ == "__main__":
    main()
