"""Training and inference speed per model on this machine, and what the sweep costs.

Synthetic height patches of the study's size (65 x 65 px by default) through the real
training step (learn.train: augmentation, AdamW, channels_last) and the one inference path
(learn.predictor), for every network of the registry at 1 and 2 threads; the baseline's
HOG features (ours against scikit-image's per-image call, the same features) and forest.
Then the wall time of the config's training side (sweep, learning curve, evaluation),
from these rates and the study's sizes, run as Snakemake runs it (`train.threads` per job,
on `--cores` cores).

    MALLOC_MMAP_THRESHOLD_=4294967296 MALLOC_TRIM_THRESHOLD_=4294967296 \\
        .venv/bin/python benchmarks/train_speed.py [--config config.yaml] [--pixels 65]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "workflow"))

import torch  # noqa: E402

from krocktrav import config as kconfig  # noqa: E402
from krocktrav.learn import baseline, models, predictor, train  # noqa: E402

AUG = {"mirror": True, "noise_m": 0.0, "dropout_p": 0.0, "dropout_px": 12}


def train_rate(name: str, x: np.ndarray, y: torch.Tensor, batch: int, seconds: float) -> float:
    """Training samples/s of the network `name` (steps for about `seconds`, after a warm-up)."""
    net = models.build(name, x.shape[-1]).to(memory_format=torch.channels_last)
    opt = torch.optim.AdamW(net.parameters(), 1e-3)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    rng = np.random.default_rng(0)
    n, done, t0 = len(x), 0, None
    for step in range(10_000):
        idx = np.sort(rng.choice(n, batch, replace=False))
        loss = loss_fn(net(models.to_input(train.augment(x[idx], AUG, rng))), y[idx])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step == 2:
            t0 = time.perf_counter()
        elif step > 2:
            done += batch
            if time.perf_counter() - t0 > seconds:
                break
    return done / (time.perf_counter() - t0)


def infer_rate(name: str, x: np.ndarray) -> float:
    net = models.build(name, x.shape[-1]).to(memory_format=torch.channels_last).eval()
    predictor.torch_logits(net, x[:256])
    t0 = time.perf_counter()
    predictor.torch_logits(net, x)
    return len(x) / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "config.yaml"))
    ap.add_argument("--pixels", type=int, default=65)
    ap.add_argument("--train-samples", type=int, default=40_000)
    ap.add_argument("--val-samples", type=int, default=4_000)
    ap.add_argument("--test-samples", type=int, default=80_000, help="all test maps together")
    ap.add_argument("--test-maps", type=int, default=13)
    ap.add_argument("--cores", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=6.0, help="timing per measurement")
    ap.add_argument("--job-overhead-s", type=float, default=12.0, help="per job: imports, MLflow")
    a = ap.parse_args()

    rng = np.random.default_rng(0)
    x = rng.normal(0, 0.05, (4096, a.pixels, a.pixels)).astype(np.float32)
    y = torch.as_tensor((rng.random(len(x)) < 0.6).astype(np.float32))
    cfg = kconfig.load(a.config)
    batch = cfg["train"]["batch_size"]
    threads = cfg["train"]["threads"]
    print(f"{a.pixels}x{a.pixels} px patches, batch {batch}, torch {torch.__version__}")
    print(f"{'model':<17}{'params':>9}  train/s 1 thr  2 thr   infer/s 1 thr  2 thr")
    rates: dict[str, dict] = {}
    for name in models.REGISTRY:
        r = {}
        for t in (1, 2):
            torch.set_num_threads(t)
            r[f"train{t}"] = train_rate(name, x, y, batch, a.seconds)
            r[f"infer{t}"] = infer_rate(name, x)
        rates[name] = r
        params = models.parameters(models.build(name, a.pixels))
        print(
            f"{name:<17}{params:>9}  {r['train1']:>13,.0f} {r['train2']:>6,.0f}"
            f"   {r['infer1']:>13,.0f} {r['infer2']:>6,.0f}"
        )

    b = cfg["train"]["baseline"]
    from skimage.feature import hog

    t0 = time.process_time()
    for p in x[:300]:
        hog(p, orientations=b["orientations"], pixels_per_cell=(b["cell_px"],) * 2)
    sk = 300 / (time.process_time() - t0)
    t0 = time.process_time()
    feats = baseline.hog_features(x, b["cell_px"], b["orientations"])
    ours = len(x) / (time.process_time() - t0)
    print(f"HOG features/s per core: ours {ours:,.0f}, scikit-image per image {sk:,.0f}", end="")
    print(f" ({ours / sk:.1f}x)")
    hp = {"seed": 0, "baseline": b}
    t0 = time.perf_counter()
    baseline.fit(hp, x, y.numpy(), threads)
    forest_rate = len(x) / (time.perf_counter() - t0)
    rates[baseline.NAME] = {"train": forest_rate, "infer": ours}
    print(f"hog_rf fit ({b['trees']} trees, {threads} threads): {forest_rate:,.0f} samples/s")
    del feats

    # The training side as Snakemake runs it: jobs of `threads` threads on `cores` cores.
    t = threads if threads in (1, 2) else 2
    slots = max(1, a.cores // threads)
    points = kconfig.sweep_points(cfg)

    def job_s(hp: dict, share: float = 1.0) -> float:
        n = a.train_samples * share
        if hp["model"] == baseline.NAME:
            r = rates[baseline.NAME]
            return n / r["infer"] + n / r["train"] + a.val_samples / r["infer"]
        r = rates[hp["model"]]
        epochs = hp["epochs"] + hp["tail_epochs"]
        return epochs * (n / r[f"train{t}"] + a.val_samples / r[f"infer{t}"])

    sweep = [job_s(p) + a.job_overhead_s for p in points]
    sel = max(points, key=lambda p: job_s(p) if p["model"] != baseline.NAME else 0)
    fractions = cfg["train"]["learning_curve"]["fractions"]
    # A learning-curve network trains for as many optimizer steps as on all runs.
    n = a.train_samples
    curve = [job_s(train.same_steps(sel, n, round(n * f)), f) + a.job_overhead_s for f in fractions]
    evaluate = 0.0
    for p in points + [sel] * len(fractions):
        r = rates[p["model"]]
        evaluate += a.test_samples / r["infer" if p["model"] == baseline.NAME else f"infer{t}"]
    evaluate += a.test_maps * a.job_overhead_s
    print(f"\nsweep of {len(points)} points ({', '.join(p['model'] for p in points)}):")
    for i, (p, s) in enumerate(zip(points, sweep, strict=True)):
        lr = f"{p['lr']:g}" if p["lr"] else "-"
        print(f"  p{i} {p['model']:<16} lr {lr:<7} seed {p['seed']}: {s:6.0f} s")
    total = (sum(sweep) + sum(curve) + evaluate) / slots
    print(
        f"estimated wall time on {a.cores} cores ({threads} threads per job): sweep "
        f"{sum(sweep) / slots:.0f} s, learning curve {sum(curve) / slots:.0f} s (worst case: "
        f"the slowest network selected), evaluation {evaluate / slots:.0f} s; "
        f"total {total:.0f} s = {total / 60:.1f} min"
    )


if __name__ == "__main__":
    main()
