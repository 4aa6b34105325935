"""A second campaign round where the first model is uncertain, against a random one.

On a finished default study (`--results`), runs the two overlays of configs/
(second_round_uncertain.yaml, second_round_random.yaml): each adds one seed of runs on
every training map, the same simulated seconds, with spawns drawn where the first
round's one-pass network is uncertain or at random, and retrains the one-pass network on
both rounds on two seeds. Then prints, for the first round alone and both arms, the
training runs' simulated seconds, their samples and share traversable, and the mean test
AUC over the test maps; and the paired differences on the same test samples (bootstrap
of whole runs, the evaluation's own replicates).

    .venv/bin/python benchmarks/second_round.py --results results --doc docs/learning.md
    .venv/bin/python benchmarks/second_round.py --results results --no-run   # table only

Each arm's folder (<results>/second_round_<arm>/) starts from copies of the first
round's terrain, logs and patches, so only the new round and what reads it runs.
"""

from __future__ import annotations

import argparse
import functools
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from readme_tables import put_file  # noqa: E402

from krocktrav import config as kconfig  # noqa: E402
from krocktrav.learn import train  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ARMS = ("random", "uncertain")
# What both rounds share: copied, with their times, so that Snakemake reruns only what
# the new seed changes. The training maps' patches are not: a copy has no Snakemake
# record of its inputs, so the new seed's runs would not make it rerun.
SHARED = ("terrain", "sim", "poses", "advancement", "calibration.json", "footprint.json")


def arm_dir(results: Path, arm: str) -> Path:
    return results / f"second_round_{arm}"


def prepare(results: Path, arm: str) -> Path:
    """The arm's folder with the shared inputs copied in, and its overlay config (the
    configs/ file with this study's folders); returns the overlay's path."""
    out = arm_dir(results, arm)
    out.mkdir(parents=True, exist_ok=True)
    for name in SHARED:
        src, dst = results / name, out / name
        if not src.exists():
            raise SystemExit(f"{src}: missing; run the default study first")
        if not dst.exists():
            (shutil.copytree if src.is_dir() else shutil.copy2)(src, dst)
    train = training_maps(results)
    for src in sorted((results / "patches").iterdir()):
        if src.name not in train and not (dst := out / "patches" / src.name).exists():
            shutil.copytree(src, dst)
    overlay = yaml.safe_load((ROOT / f"configs/second_round_{arm}.yaml").read_text())
    overlay["results"] = str(out)
    if arm == "uncertain":
        # The first round's one-pass network (sweep point p6 of config.yaml's sweep).
        first = onepass_models(results)[0]
        overlay["second_round"]["model"] = str(results / f"models/{first}/model.pt")
    path = out / "overlay.yaml"
    path.write_text(yaml.safe_dump(overlay, sort_keys=False))
    return path


def run_arm(results: Path, arm: str, cores: int) -> float:
    overlay = prepare(results, arm)
    target = arm_dir(results, arm) / "evaluation/models.csv"
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            "-m",
            "snakemake",
            str(target),
            "--cores",
            str(cores),
            "--configfile",
            str(overlay),
        ],  # fmt: skip
        cwd=ROOT,
        check=True,
    )
    return time.perf_counter() - t0


SEEDS = (0, 1)  # the one-pass network's training seeds compared in every study


def onepass_models(results: Path) -> list[str]:
    """The model names of the one-pass network trained on all training runs on SEEDS (the
    first round's are its sweep point and ensemble member ens1), sweep points first."""
    m = pd.read_csv(results / "evaluation/models.csv")
    m = m[(m["model"] == "onepass") & (m["train_fraction"] == 1.0)]
    m = m.sort_values("model_name", key=lambda n: ~n.str.fullmatch(r"p\d+"), kind="stable")
    by_seed: dict[int, str] = {}
    for seed, name in zip(m["seed"], m["model_name"], strict=True):
        by_seed.setdefault(int(seed), name)
    missing = [s for s in SEEDS if s not in by_seed]
    if missing:
        raise SystemExit(f"{results}/evaluation/models.csv: no one-pass model of seed {missing}")
    return [by_seed[s] for s in SEEDS]


def training_maps(results: Path) -> set[str]:
    """The maps whose runs train (and validate) the study's models."""
    return {
        m
        for split in ("train", "validation")
        for m in pd.read_parquet(results / f"dataset/{split}.parquet", columns=["map"])["map"]
    }


@functools.cache  # every row of both tables reads its folder's runs: read them once
def training_runs(results: Path) -> pd.DataFrame:
    """One row per training run (map, seed, episode) with its simulated seconds."""
    rows = []
    for m in sorted(training_maps(results)):
        for f in sorted((results / "poses" / m).glob("seed*.parquet")):
            p = pd.read_parquet(f, columns=["seed", "episode", "end_s"])
            rows.append(p.groupby(["seed", "episode"], as_index=False).first().assign(map=m))
    return pd.concat(rows, ignore_index=True)


def seen_runs(results: Path, fraction: float = 1.0, seed: int = 0) -> pd.DataFrame:
    """The runs (map, seed, episode) a model learned from, with their simulated seconds:
    the training split's (a learning-curve model's share of them: learn.train's own draw)
    and the validation split's."""
    cols = ["map", "seed", "episode"]
    tr = pd.read_parquet(results / "dataset/train.parquet", columns=cols)
    va = pd.read_parquet(results / "dataset/validation.parquet", columns=cols)
    seen = pd.concat([train.subsample_runs(tr, fraction, seed), va]).drop_duplicates()
    return seen.merge(training_runs(results), on=cols, how="left")


def curve(results: Path) -> str:
    """Test AUC against the simulated seconds the model learned from: the first round's
    learning curve (seed 0, random spawns) and each round's seed-0 one-pass network."""
    lc_seed = kconfig.validate(kconfig.load(ROOT / "config.yaml"))["train"]["learning_curve"]
    m = pd.read_csv(results / "evaluation/models.csv")
    lc = m[(m["model"] == "onepass") & (m["train_fraction"] < 1.0)].sort_values("train_fraction")
    rows = [(f"first round, {f:.0%} of its training runs ({n})", results, n, f)
            for n, f in zip(lc["model_name"], lc["train_fraction"], strict=True)]  # fmt: skip
    first = onepass_models(results)[0]
    rows.append((f"first round ({first})", results, first, 1.0))
    for arm in ARMS:
        r = arm_dir(results, arm)
        rows.append((f"+ {arm} round ({onepass_models(r)[0]})", r, onepass_models(r)[0], 1.0))
    lines = [
        "| seed 0, trained on | runs seen | their simulated s | mean test AUC [95%] |",
        "|---|---|---|---|",
    ]
    for label, r, name, f in rows:
        seen = seen_runs(r, f, lc_seed["seed"])
        row = pd.read_csv(r / "evaluation/models.csv").set_index("model_name").loc[name]
        lines.append(
            f"| {label} | {len(seen):,} | {seen['end_s'].sum():,.0f} | "
            f"{row['test_auc_mean']:.3f} [{row['test_auc_mean_lo']:.3f}, "
            f"{row['test_auc_mean_hi']:.3f}] |"
        )
    return "\n".join(lines)


def replicates(results: Path, names: list[str]) -> tuple[np.ndarray, list[str]]:
    """(n_boot,) mean over the test maps of the models' mean AUC per bootstrap replicate
    (the evaluation's seeded replicates: the same resamples of runs for every model), and
    the maps in the mean (those where every model has an AUC)."""
    per_map, kept = [], []
    for f in sorted((results / "evaluation").glob("*.bootstrap.parquet")):
        m = f.name.removesuffix(".bootstrap.parquet")
        b = pd.read_parquet(f)
        a = np.stack([b[b["model"] == n].sort_values("replicate")["auc"].to_numpy()
                      for n in names]).mean(axis=0)  # fmt: skip
        if np.isfinite(a).any():
            per_map.append(a)
            kept.append(m)
    return np.nanmean(np.stack(per_map), axis=0), kept


def point(results: Path, names: list[str]) -> float:
    m = pd.read_csv(results / "evaluation/models.csv").set_index("model_name")
    return float(m.loc[names, "test_auc_mean"].mean())


def ci(v: np.ndarray) -> str:
    lo, hi = np.nanquantile(v, [0.025, 0.975])
    return f"[{lo:.3f}, {hi:.3f}]"


def table(results: Path) -> str:
    studies = {"first round only": results} | {
        f"+ {arm} round": arm_dir(results, arm) for arm in ARMS
    }
    lines = [
        "| training data | runs | simulated s | samples | traversable | test AUC seed 0 "
        "| seed 1 | mean of seeds [95%] | test ECE |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    reps, names_of, per_map = {}, {}, {}
    for label, r in studies.items():
        names = names_of[label] = onepass_models(r)
        runs = training_runs(r)
        train = pd.read_parquet(r / "dataset/train.parquet", columns=["label"])
        m = pd.read_csv(r / "evaluation/models.csv").set_index("model_name")
        reps[label], maps = replicates(r, names)
        per_map[label] = m.loc[names, [f"auc_{k}" for k in maps]].mean(axis=0)
        per_seed = " | ".join(f"{m.loc[n, 'test_auc_mean']:.3f}" for n in names)
        lines.append(
            f"| {label} | {len(runs):,} | {runs['end_s'].sum():,.0f} | {len(train):,} "
            f"| {train['label'].mean():.1%} | {per_seed} | {point(r, names):.3f} "
            f"{ci(reps[label])} | {m.loc[names, 'test_ece_mean'].mean():.3f} |"
        )
    first, rnd, unc = studies
    lines += ["", "| paired difference (same test samples) | mean test AUC [95%] |", "|---|---|"]
    for a, b in ((unc, rnd), (rnd, first), (unc, first)):
        d = point(studies[a], names_of[a]) - point(studies[b], names_of[b])
        lines.append(f"| {a.lstrip('+ ')} minus {b.lstrip('+ ')} | {d:+.3f} "
                     f"{ci(reps[a] - reps[b])} |")  # fmt: skip
    lines += ["", "| test map | " + " | ".join(studies) + " |", "|---|---|---|---|"]
    for k in maps:
        lines.append(
            f"| {k} | " + " | ".join(f"{per_map[s][f'auc_{k}']:.3f}" for s in studies) + " |"
        )
    models = "; ".join(f"{k}: {', '.join(v)}" for k, v in names_of.items())
    lines.append(
        f"\nMeans over the {len(maps)} test maps with both labels, of the one-pass network "
        f"on seeds {' and '.join(map(str, SEEDS))} (models {models}); intervals: the "
        "evaluation's bootstrap of whole test runs (the training seeds' spread is in the two "
        "seed columns, not in the intervals)."
    )
    return "\n".join(lines)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results", help="a finished default study")
    p.add_argument("--no-run", action="store_true", help="only the table of finished arms")
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1)
    p.add_argument("--doc", help="a Markdown file with <!-- table:second_round --> markers")
    a = p.parse_args()
    results = Path(a.results).resolve()
    if not a.no_run:
        for arm in ARMS:
            print(f"{arm}: {run_arm(results, arm, a.cores):.0f} s", flush=True)
    block = table(results) + "\n\n" + curve(results)
    print(block)
    if a.doc:
        put_file(a.doc, "second_round", block)


if __name__ == "__main__":
    main()
