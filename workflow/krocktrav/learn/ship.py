"""The model that ships with the package, and its model card, from a finished study.

`ship` copies one sweep point's model file byte for byte (its checksum, learn.predictor
.digest, is verified on the way) into the package's models folder and writes the card
from the study's own result files: training maps (dataset/train.parquet), patch
geometry, resolution and calibration (the model file), validation metrics
(models/<point>/metrics.json), test AUCs with their 95% intervals (evaluation/models.csv
and evaluation/<map>.json). Nothing in the card is typed by hand.
"""

from __future__ import annotations

import logging
import math
import shutil
from pathlib import Path

from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import atomic_path, read_json, read_parquet, write_json

log = logging.getLogger(__name__)

NAME = "onepass"  # the shipped file's stem: models/onepass.pt, onepass.card.json / .md


def _num(v) -> float | None:
    """A JSON-safe number: NaN (a single-class map's AUC) becomes null."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def find_point(results: Path, model: str) -> str:
    """The sweep point (p<i>) that trained `model`; with several seeds the best on
    validation (test maps choose nothing)."""
    found = []
    for m in sorted((results / "models").glob("p*/metrics.json")):
        info = read_json(m)
        if info.get("hyperparameters", {}).get("model") == model:
            found.append(info)
    if not found:
        raise MissingFileError(
            f"{results}/models: no sweep point trained model '{model}' (models/p*/metrics.json)"
        )
    return max(found, key=lambda p: _num(p.get("val_auc")) or -1.0)["name"]


def build_card(results: str | Path, point: str) -> dict:
    """The model card of sweep point `point` of the study in `results`."""
    import pandas as pd

    from krocktrav import __version__
    from krocktrav.learn import predictor

    results = Path(results)
    model_file = results / "models" / point / "model.pt"
    pred = predictor.load(model_file, device="cpu")  # verifies the checksum
    metrics = read_json(results / "models" / point / "metrics.json")
    models_csv = results / "evaluation" / "models.csv"
    if not models_csv.is_file():
        raise MissingFileError(f"{models_csv}: the study's evaluation is not finished")
    table = pd.read_csv(models_csv)
    rows = table[table["model_name"] == point]
    if rows.empty:
        raise DataError(f"{models_csv}: no row for model_name '{point}'")
    row = rows.iloc[0]
    summary = read_json(results / "evaluation" / "summary.json")
    per_map = {}
    for name in summary["maps"]:
        e = read_json(results / "evaluation" / f"{name}.json")
        m = e["models"][point]
        per_map[name] = {
            "auc": _num(m["auc"]),
            "auc_95": [_num(m.get("auc_lo")), _num(m.get("auc_hi"))],
            "single_class": bool(e["single_class"]),
        }
    train_maps = sorted(
        read_parquet(results / "dataset" / "train.parquet", columns=["map"])["map"].unique()
    )
    sel = read_json(results / "models" / "selected.json")
    sel_row = table[table["model_name"] == sel["point"]].iloc[0]
    import torch

    ckpt = torch.load(model_file, map_location="cpu", weights_only=True)
    return {
        "model": pred.name,
        "point": point,
        "file": f"{NAME}.pt",
        "content_sha256": ckpt["sha256"],
        "parameters": int(metrics.get("parameters") or 0),
        "value": "calibrated probability that Krock advances more than the label threshold "
        "over the advancement window from a pose, given the heightmap patch around it",
        "patch_geometry": pred.geometry,
        "resolution_m": pred.geometry["resolution_m"],
        "calibration": {"temperature": pred.temperature, "bias": pred.bias, **pred.calibration},
        "training": {
            "maps": [str(m) for m in train_maps],
            "train_samples": metrics.get("train_samples"),
            "val_samples": metrics.get("val_samples"),
            "hyperparameters": metrics.get("hyperparameters"),
            "best_epoch": metrics.get("epoch"),
            "epochs_run": metrics.get("epochs_run"),
        },
        "validation": {
            k.removeprefix("val_"): _num(metrics[k])
            for k in ("val_auc", "val_accuracy", "val_precision", "val_recall", "val_f1")
            if k in metrics
        },
        "test": {
            "maps": summary["maps"],
            "maps_in_mean": int(row["test_maps_in_mean"]),
            "auc_mean": _num(row["test_auc_mean"]),
            "auc_mean_95": [_num(row["test_auc_mean_lo"]), _num(row["test_auc_mean_hi"])],
            "average_precision_mean": _num(row["test_average_precision_mean"]),
            "average_precision_mean_95": [
                _num(row["test_average_precision_mean_lo"]),
                _num(row["test_average_precision_mean_hi"]),
            ],
            "ece_mean": _num(row["test_ece_mean"]),
            "per_map": per_map,
            "intervals": "95% bootstrap over runs (per map; the mean's from the maps' "
            "replicates), evaluation/models.csv and evaluation/<map>.json",
        },
        "study_selected_model": {
            "point": sel["point"],
            "model": sel["hyperparameters"]["model"],
            "test_auc_mean": _num(sel_row["test_auc_mean"]),
            "test_auc_mean_95": [
                _num(sel_row["test_auc_mean_lo"]),
                _num(sel_row["test_auc_mean_hi"]),
            ],
        },
        "built_by": f"krocktrav {__version__} ship-model",
        "sources": [
            f"models/{point}/model.pt",
            f"models/{point}/metrics.json",
            "models/selected.json",
            "dataset/train.parquet",
            "evaluation/models.csv",
            "evaluation/summary.json",
            *[f"evaluation/{m}.json" for m in summary["maps"]],
        ],
    }


def _interval(v: list) -> str:
    return "n/a" if None in v else f"[{v[0]:.3f}, {v[1]:.3f}]"


def card_markdown(card: dict) -> str:
    g, t, c = card["patch_geometry"], card["test"], card["calibration"]
    auc = "n/a" if t["auc_mean"] is None else f"{t['auc_mean']:.3f}"
    lines = [
        f"# Model card: `{card['model']}` (study point {card['point']})",
        "",
        f"Built by `{card['built_by']}` from the study's result files; do not edit.",
        "",
        f"- Output: {card['value']}.",
        f"- Parameters: {card['parameters']:,}; content SHA-256 `{card['content_sha256']}`.",
        f"- Patch: {g['pixels']} x {g['pixels']} px at {g['resolution_m']} m, "
        f"{g['behind_m']} m behind and {g['ahead_m']} m ahead of the pose.",
        f"- Label: traversable when Krock advances more than "
        f"{g.get('threshold_m', float('nan')):.3f} m in {g.get('window_s', float('nan')):g} s "
        "from the pose without a fall (threshold: the study's flat-ground calibration).",
        f"- Calibration: {c.get('method', 'temperature')}, P = sigmoid(logit / "
        f"{c['temperature']:.3f} + {c.get('bias', 0.0):.3f}), chosen and fitted on validation "
        f"(ECE {c.get('val_ece_before', float('nan')):.3f} -> "
        f"{c.get('val_ece_after', float('nan')):.3f}).",
        f"- Training maps ({len(card['training']['maps'])}): "
        + ", ".join(card["training"]["maps"])
        + f"; {card['training']['train_samples']} training and "
        f"{card['training']['val_samples']} validation samples.",
        f"- Validation AUC {card['validation'].get('auc', float('nan')):.3f}.",
        f"- Test AUC, mean over {t['maps_in_mean']} held-out maps: **{auc}** "
        f"(95% {_interval(t['auc_mean_95'])}); the study's selected model "
        f"({card['study_selected_model']['model']}): "
        f"{card['study_selected_model']['test_auc_mean'] or float('nan'):.3f} "
        f"({_interval(card['study_selected_model']['test_auc_mean_95'])}).",
        "",
        "| test map | AUC | 95% interval |",
        "|---|---|---|",
    ]
    for name, m in t["per_map"].items():
        a = "single class" if m["auc"] is None else f"{m['auc']:.3f}"
        lines.append(f"| {name} | {a} | {_interval(m['auc_95'])} |")
    return "\n".join(lines) + "\n"


def ship(results: str | Path, out_dir: str | Path, point: str | None = None) -> dict:
    """Copy the study's one-pass model (or sweep point `point`) into `out_dir` with its
    card (JSON and Markdown); returns the card."""
    results = Path(results)
    point = point or find_point(results, NAME)
    card = build_card(results, point)
    out = Path(out_dir)
    with atomic_path(out / f"{NAME}.pt") as tmp:
        shutil.copyfile(results / "models" / point / "model.pt", tmp)
    size = (out / f"{NAME}.pt").stat().st_size
    card["file_bytes"] = size
    write_json(out / f"{NAME}.card.json", card)
    with atomic_path(out / f"{NAME}.card.md") as tmp:
        tmp.write_text(card_markdown(card))
    log.info("shipped %s (%s, %d bytes) to %s", point, card["model"], size, out)
    return card
