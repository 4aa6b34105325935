"""Train one model: a plain loop, best epoch chosen by validation AUC, then calibrated.

Schedule (the reference thesis's): one cycle over `epochs` epochs up to `lr`, then
`tail_epochs` at `lr * tail_lr_factor`; training stops early after `patience` epochs
without a better validation AUC. Augmentation is label-independent: a left-right mirror
(the robot is symmetric), Gaussian height noise and coarse dropout (one square set to the
pose's height). The baseline `hog_rf` goes through the same `run` (learn.baseline).
"""

from __future__ import annotations

import copy
import logging
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from krocktrav.data.dataset import PatchSet
from krocktrav.errors import KrockError
from krocktrav.files import atomic_path, read_json, write_json
from krocktrav.learn import baseline, metrics, models, predictor, temperature_scaling

log = logging.getLogger(__name__)


def augment(x: np.ndarray, aug: dict, rng: np.random.Generator) -> np.ndarray:
    """A batch of (n, p, p) patches, augmented without looking at the labels."""
    n, p, _ = x.shape
    if aug["mirror"]:
        flip = rng.random(n) < 0.5
        x = np.where(flip[:, None, None], x[:, ::-1, :], x)
    if aug["noise_m"] > 0:
        x = x + rng.normal(0.0, aug["noise_m"], x.shape).astype(np.float32)
    if aug["dropout_p"] > 0:
        s = min(aug["dropout_px"], p)
        r0, c0 = rng.integers(0, p - s + 1, (2, n))
        ar = np.arange(p)
        rows = (ar[None] >= r0[:, None]) & (ar[None] < r0[:, None] + s)
        cols = (ar[None] >= c0[:, None]) & (ar[None] < c0[:, None] + s)
        hit = (rng.random(n) < aug["dropout_p"])[:, None, None]
        x = np.where(hit & rows[:, :, None] & cols[:, None, :], np.float32(0), x)
    return np.ascontiguousarray(x, np.float32)


def _lr_at(hp: dict, epoch: int) -> float | None:
    """The tail's constant rate, or None inside the one-cycle phase."""
    return hp["lr"] * hp["tail_lr_factor"] if epoch >= hp["epochs"] else None


def fit(
    hp: dict,
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    device: str = "cpu",
    on_epoch=lambda metrics, step: None,
) -> tuple[nn.Module, dict, np.ndarray]:
    """Adam, one cycle then a low-rate tail; returns the network at its best validation AUC,
    that epoch's metrics and its validation logits."""
    torch.manual_seed(hp["seed"])
    rng = np.random.default_rng(hp["seed"])
    dev = torch.device(device)
    net = models.build(hp["model"], x_train.shape[-1]).to(dev).to(memory_format=torch.channels_last)
    opt = torch.optim.AdamW(net.parameters(), lr=hp["lr"], weight_decay=hp["weight_decay"])
    bs = hp["batch_size"]
    steps = max(1, int(np.ceil(len(x_train) / bs)))
    cycle = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=hp["lr"], total_steps=hp["epochs"] * steps
    )
    loss_fn = nn.BCEWithLogitsLoss()
    y_t = torch.as_tensor(np.asarray(y_train, np.float32))
    best: dict = {"val_auc": -np.inf}
    best_state, best_logits, since_best = None, None, 0
    total_epochs = hp["epochs"] + hp["tail_epochs"]
    for epoch in range(total_epochs):
        tail_lr = _lr_at(hp, epoch)
        if tail_lr is not None:
            for g in opt.param_groups:
                g["lr"] = tail_lr
        net.train()
        order = rng.permutation(len(x_train))
        total, t0 = 0.0, time.perf_counter()
        for b in range(steps):
            idx = np.sort(order[b * bs : (b + 1) * bs])  # sorted reads from the memory map
            xb = models.to_input(augment(x_train[idx], hp["augment"], rng), dev)
            loss = loss_fn(net(xb), y_t[idx].to(dev))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if tail_lr is None:
                cycle.step()
            total += loss.item() * len(idx)
        train_s = time.perf_counter() - t0
        logits = predictor.torch_logits(net, x_val, device=device)
        m = metrics.summary(y_val, predictor.sigmoid(logits))
        em = {
            "train_loss": total / len(x_train),
            "val_auc": m["auc"],
            "val_accuracy": m["accuracy"],
            "train_samples_per_s": len(x_train) / train_s,
            "lr": opt.param_groups[0]["lr"],
        }
        on_epoch(em, epoch)
        log.info(
            "epoch %d/%d: loss %.4f, val AUC %.4f, val accuracy %.4f, %.0f samples/s, lr %.2g",
            epoch + 1,
            total_epochs,
            em["train_loss"],
            em["val_auc"],
            em["val_accuracy"],
            em["train_samples_per_s"],
            em["lr"],
        )
        auc = m["auc"] if np.isfinite(m["auc"]) else -1.0
        if auc > best["val_auc"] or best_state is None:
            best = {"epoch": epoch, **_val_metrics(m)}
            best["val_auc"] = auc if np.isfinite(m["auc"]) else float("nan")
            best_state = copy.deepcopy(net.state_dict())
            best_logits, since_best = logits, 0
        else:
            since_best += 1
            if hp["patience"] is not None and since_best >= hp["patience"]:
                log.info("early stop: no better validation AUC for %d epochs", since_best)
                break
    best["epochs_run"] = epoch + 1
    net.load_state_dict(best_state)
    return net, best, best_logits


def _val_metrics(m: dict) -> dict:
    return {f"val_{k}": float(m[k]) for k in ("auc", "accuracy", "precision", "recall", "f1")}


def fit_baseline(
    hp: dict, x_train, y_train, x_val, y_val, threads: int
) -> tuple[object, dict, np.ndarray]:
    t0 = time.perf_counter()
    forest = baseline.fit(hp, x_train, y_train, threads)
    logits = baseline.logits(forest, hp, x_val)
    m = metrics.summary(y_val, predictor.sigmoid(logits))
    best = {"epoch": 0, "epochs_run": 1, **_val_metrics(m)}
    log.info(
        "forest of %d trees: val AUC %.4f, val accuracy %.4f, %.0f samples/s",
        hp["baseline"]["trees"],
        m["auc"],
        m["accuracy"],
        len(x_train) / (time.perf_counter() - t0),
    )
    return forest, best, logits


def check_hyperparameters(hp: dict) -> dict:
    """The configuration's hyperparameters (config.hyperparameters, from the schema), in
    their order; a missing one is an error naming it."""
    from krocktrav.config import hyperparameters

    keys = hyperparameters()
    missing = [k for k in keys if k not in hp]
    if missing:
        raise KrockError(f"train --hp: missing hyperparameters {missing}")
    return {k: hp[k] for k in keys}


def train_model(
    hp: dict,
    threads: int,
    device: str,
    train_set: PatchSet,
    val_set: PatchSet,
    geometry: dict,
    out_model: str | Path,
    on_epoch=lambda metrics, step: None,
) -> tuple[dict, predictor.Predictor]:
    """Train, calibrate on validation and write the model file; returns the validation
    metrics (best epoch, temperature, ECE before and after) and the loaded model."""
    hp = check_hyperparameters(hp)
    torch.set_num_threads(threads)
    dev = str(models.device(device))
    # The CPU kernels these networks use are deterministic as they are (tests check it);
    # torch.use_deterministic_algorithms would import torch's compiler stack (~7 s a job).
    torch.backends.cudnn.deterministic, torch.backends.cudnn.benchmark = True, False
    x_train, x_val = train_set.patches(), val_set.patches()
    t0 = time.perf_counter()
    if hp["model"] == baseline.NAME:
        obj, best, val_logits = fit_baseline(
            hp, x_train, train_set.labels, x_val, val_set.labels, threads
        )
        kw, params = {"forest": obj}, 0
    else:
        obj, best, val_logits = fit(
            hp, x_train, train_set.labels, x_val, val_set.labels, dev, on_epoch
        )
        kw, params = {"net": obj}, models.parameters(obj)
    # The calibration method (none, temperature, Platt) chosen on held-out validation runs.
    chosen = temperature_scaling.choose(
        val_logits, val_set.labels, metrics.run_ids(val_set.samples)
    )
    temperature, bias = chosen["temperature"], chosen["bias"]
    cal = {
        "method": chosen["method"],
        "fitted_on": "validation",
        "cv_folds": chosen["folds"],
        "cv": chosen["cv"],
        "val_ece_before": temperature_scaling.ece(predictor.sigmoid(val_logits), val_set.labels),
        "val_ece_after": temperature_scaling.ece(
            predictor.calibrate(val_logits, temperature, bias), val_set.labels
        ),
    }
    content = predictor.model_file(hp["model"], hp, geometry, temperature, cal, bias=bias, **kw)
    with atomic_path(out_model) as tmp:
        torch.save(content, tmp)
    result = {
        **best,
        "hyperparameters": hp,
        "temperature": temperature,
        "bias": bias,
        **cal,
        "parameters": params,
        "train_samples": len(train_set),
        "val_samples": len(val_set),
        "train_s": time.perf_counter() - t0,
        "device": dev,
    }
    log.info(
        "best epoch %d: val AUC %.4f; calibration %s (temperature %.3f, bias %.3f), "
        "val ECE %.4f -> %.4f",
        best["epoch"] + 1,
        best["val_auc"],
        cal["method"],
        temperature,
        bias,
        cal["val_ece_before"],
        cal["val_ece_after"],
    )
    return result, predictor.load(out_model, device)


def run(
    hp: dict,
    name: str,
    threads: int,
    device: str,
    train_parquet: str,
    validation_parquet: str,
    patch_dirs: list[str],
    geometry_json: str,
    study_json: str,
    out_dir: str,
    fraction: float = 1.0,
    fraction_seed: int = 0,
    role: str = "sweep-point",
    exclude_maps: list[str] | None = None,
) -> dict:
    """Train the model `name` (a sweep point `p<i>` or a learning-curve model) with
    hyperparameters `hp` on the split tables, whose patches are in `patch_dirs`; log it as a
    child of the study run. `fraction` < 1 keeps that share of the training runs (seeded).
    `exclude_maps`: every sample of these maps leaves both tables (the held-out model that
    maps them for the planner's tuning, nav.tune)."""
    from krocktrav.learn import tracking

    hp = check_hyperparameters(hp)
    exclude = sorted(exclude_maps or [])
    all_samples = without_maps(PatchSet(train_parquet, patch_dirs).samples, exclude)
    train_samples = subsample_runs(all_samples, fraction, fraction_seed)
    hp = same_steps(hp, len(all_samples), len(train_samples))
    train_set = PatchSet(train_samples, patch_dirs)
    val_set = PatchSet(
        without_maps(PatchSet(validation_parquet, patch_dirs).samples, exclude, check=False),
        patch_dirs,
    )
    out = Path(out_dir)
    run_args = (study_json, name, role, hp, train_set, val_set, fraction, exclude)
    with tracking.training_run(*run_args) as run:
        result, model = train_model(
            hp,
            threads,
            device,
            train_set,
            val_set,
            read_json(geometry_json),
            out / "model.pt",
            on_epoch=run.log_epoch,
        )
        result.update(name=name, fraction=fraction, run_id=run.run_id)
        if exclude:
            result["excluded_maps"] = exclude
        run.finish(result, model, val_set)
    write_json(out / "metrics.json", result)
    return result


def same_steps(hp: dict, n_all: int, n_kept: int) -> dict:
    """A network trained on `n_kept` of the `n_all` training samples (a learning-curve
    model) gets its epochs (one-cycle and tail) and patience multiplied by n_all / n_kept,
    rounded: as many optimizer steps as on all of them. With the epochs kept, a 10% share
    trains for a tenth of the steps and the curve measures the optimizer, not the data
    (seen: 42 steps, a validation AUC below 0.5). The baseline has no epochs: left as is."""
    if n_kept >= n_all or hp["model"] == baseline.NAME:
        return hp
    k = n_all / max(n_kept, 1)
    out = {**hp, "epochs": max(1, round(hp["epochs"] * k))}
    out["tail_epochs"] = round(hp["tail_epochs"] * k)
    if hp["patience"] is not None:  # as many steps without a better validation AUC
        out["patience"] = max(1, round(hp["patience"] * k))
    return out


def without_maps(samples, maps: list[str], check: bool = True):
    """The samples of every map but `maps`; with `check`, a name that holds no sample is an
    error (a typo would otherwise train on everything)."""
    if not maps:
        return samples
    missing = sorted(set(maps) - set(samples["map"].unique()))
    if check and missing:
        raise KrockError(f"--exclude-maps: {', '.join(missing)} hold no training sample")
    return samples[~samples["map"].isin(maps)].reset_index(drop=True)


def subsample_runs(samples, fraction: float, seed: int):
    """`fraction` of the whole runs (map, seed, episode), drawn with `seed`, every sample of a
    kept run kept: the learning curve's smaller training sets (nested: 10% within 30%)."""
    if fraction >= 1.0:
        return samples
    runs = metrics.run_ids(samples)
    uniq = np.unique(runs)
    rank = np.random.default_rng(seed).permutation(len(uniq))
    k = max(1, round(fraction * len(uniq)))
    keep = set(uniq[rank < k])
    return samples[np.isin(runs, list(keep))].reset_index(drop=True)
