"""Train one sweep point: a plain loop, best epoch chosen by validation AUC only."""

from __future__ import annotations

import copy
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from krocktrav.data.dataset import PatchSet
from krocktrav.errors import KrockError
from krocktrav.io import atomic_path, read_json, write_json
from krocktrav.learn import metrics, models
from krocktrav.learn.tracking import open_study


def predict(model: nn.Module, patches: np.ndarray, batch: int = 512) -> np.ndarray:
    """Traversability probabilities of (n, p, p) patches."""
    model.eval()
    out = []
    with torch.no_grad():
        for b in range(0, len(patches), batch):
            out.append(torch.sigmoid(model(models.to_input(patches[b : b + batch]))).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def fit(
    hp: dict,
    x_train: np.ndarray,
    y_train: np.ndarray,
    x_val: np.ndarray,
    y_val: np.ndarray,
    log=lambda metrics, step: None,
) -> tuple[nn.Module, dict]:
    """Adam with a one-cycle schedule; returns the model at its best validation AUC."""
    torch.manual_seed(hp["seed"])
    rng = np.random.default_rng(hp["seed"])
    model = models.build(hp["model"], x_train.shape[-1]).to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(model.parameters(), lr=hp["lr"], weight_decay=hp["weight_decay"])
    steps = max(1, int(np.ceil(len(x_train) / hp["batch_size"])))
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=hp["lr"], total_steps=hp["epochs"] * steps
    )
    loss_fn = nn.BCEWithLogitsLoss()
    best = {"val_auc": -1.0}
    best_state = None
    for epoch in range(hp["epochs"]):
        model.train()
        order = rng.permutation(len(x_train))
        # Mirror half the patches left-right: the robot is symmetric, the label is not changed.
        flip = rng.random(len(x_train)) < 0.5
        total, t0 = 0.0, time.perf_counter()
        for b in range(steps):
            idx = order[b * hp["batch_size"] : (b + 1) * hp["batch_size"]]
            xb = x_train[idx]
            xb = np.where(flip[idx, None, None], xb[:, ::-1, :], xb)
            logits = model(models.to_input(np.ascontiguousarray(xb)))
            loss = loss_fn(logits, torch.as_tensor(y_train[idx]))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            total += loss.item() * len(idx)
        probs = predict(model, x_val)
        m = metrics.summary(y_val, probs)
        epoch_metrics = {
            "train_loss": total / len(x_train),
            "val_auc": m["auc"],
            "val_accuracy": m["accuracy"],
            "train_samples_per_s": len(x_train) / (time.perf_counter() - t0),
        }
        log(epoch_metrics, epoch)
        if m["auc"] > best["val_auc"] or best_state is None:
            best = {
                "epoch": epoch,
                "val_auc": m["auc"],
                "val_accuracy": m["accuracy"],
                "val_precision": m["precision"],
                "val_recall": m["recall"],
            }
            best_state = copy.deepcopy(model.state_dict())
    model.load_state_dict(best_state)
    return model, best


HYPERPARAMETERS = ("model", "epochs", "batch_size", "lr", "weight_decay", "seed")


def run(
    hp: dict,
    point: int,
    threads: int,
    train_parquet: str,
    validation_parquet: str,
    patch_dirs: list[str],
    geometry_json: str,
    study_json: str,
    out_dir: str,
) -> dict:
    """Train sweep point `point` with hyperparameters `hp` (config.sweep_points gives them)
    on the split tables, whose patches are in `patch_dirs` (one folder per map)."""
    import mlflow

    missing = [k for k in HYPERPARAMETERS if k not in hp]
    if missing:
        raise KrockError(f"train --hp: missing hyperparameters {missing}")
    hp = {k: hp[k] for k in HYPERPARAMETERS}
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True)
    train_set = PatchSet(train_parquet, patch_dirs)
    val_set = PatchSet(validation_parquet, patch_dirs)
    x_train, x_val = train_set.patches(), val_set.patches()

    study = open_study(study_json)
    with mlflow.start_run(
        experiment_id=study["experiment_id"],
        run_name=f"p{point}",
        tags={"mlflow.parentRunId": study["study_run_id"], "krocktrav.role": "sweep-point"},
    ) as run:
        mlflow.log_params(
            {
                **hp,
                "point": point,
                "train_samples": len(x_train),
                "val_samples": len(x_val),
                "patch_pixels": x_train.shape[-1],
            }
        )
        model, best = fit(
            hp,
            x_train,
            train_set.labels,
            x_val,
            val_set.labels,
            log=lambda m, step: mlflow.log_metrics(m, step=step),
        )
        mlflow.log_metrics({f"best_{k}": v for k, v in best.items()})
        out = Path(out_dir)
        with atomic_path(out / "model.pt") as tmp:
            torch.save(
                {
                    "model": hp["model"],
                    "pixels": int(x_train.shape[-1]),
                    "state_dict": model.state_dict(),
                    "hyperparameters": hp,
                    # The patch geometry the model reads (learn.predictor.GEOMETRY_KEYS).
                    "geometry": read_json(geometry_json),
                },
                tmp,
            )
        mlflow.log_artifact(str(out / "model.pt"))
        result = {
            "point": point,
            "hyperparameters": hp,
            **best,
            "run_id": run.info.run_id,
            "parameters": models.parameters(model),
        }
    write_json(out / "metrics.json", result)
    return result
