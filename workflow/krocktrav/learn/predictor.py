"""A trained model as every later stage sees it: patches in, probabilities out.

The model file (`models/selected/model.pt`, or any point's `model.pt`) holds the model's
name, its weights (a network's state_dict, or the baseline's forest as skops bytes), its
hyperparameters, the patch geometry it was trained on and its probability calibration
(p = sigmoid(logit / temperature + bias), the method chosen and fitted on validation:
learn.temperature_scaling). Evaluation, traversability maps, explanations and
planning load it with `load` and never branch on the model's name.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError, MissingFileError

# Geometry keys a patch must agree on with the model (docs/patches.md).
GEOMETRY_KEYS = ("pixels", "resolution_m", "behind_m", "ahead_m", "pose_row", "pose_col")
FORMAT = 2  # model file layout (docs/formats.md)


@dataclass
class Predictor:
    name: str
    geometry: dict
    temperature: float = 1.0
    net: object = None  # torch.nn.Module for the networks
    hyperparameters: dict = field(default_factory=dict)
    forest: object = None  # scikit-learn forest for the baseline
    calibration: dict = field(default_factory=dict)
    device: str = "cpu"
    bias: float = 0.0  # the calibration's shift (Platt scaling; 0 for a temperature)

    @property
    def backend(self) -> str:
        return "forest" if self.forest is not None else "torch"

    def logits(self, patches: np.ndarray, batch: int = 1024) -> np.ndarray:
        """Uncalibrated logits of (n, p, p) float32 patches (heights relative to the pose)."""
        if self.forest is not None:
            from krocktrav.learn import baseline

            return baseline.logits(self.forest, self.hyperparameters, patches)
        return torch_logits(self.net, patches, batch, self.device)

    def calibrated(self, logits: np.ndarray) -> np.ndarray:
        """The calibrated probabilities of these logits (float32)."""
        return calibrate(logits, self.temperature, self.bias)

    def predict(self, patches: np.ndarray, batch: int = 1024) -> np.ndarray:
        """Calibrated traversability probabilities of (n, p, p) patches."""
        return self.calibrated(self.logits(patches, batch))

    def check_geometry(self, geometry: dict, source: str) -> None:
        """Refuse patches cut with another geometry than the model's (naming `source`)."""
        diff = {
            k: (self.geometry.get(k), geometry.get(k))
            for k in GEOMETRY_KEYS
            if k in self.geometry and self.geometry.get(k) != geometry.get(k)
        }
        if diff:
            raise DataError(f"{source}: patch geometry differs from the model's: {diff}")


def sigmoid(z: np.ndarray) -> np.ndarray:
    return (1.0 / (1.0 + np.exp(-np.asarray(z, np.float64)))).astype(np.float32)


def calibrate(logits: np.ndarray, temperature: float = 1.0, bias: float = 0.0) -> np.ndarray:
    """sigmoid(logit / temperature + bias): every calibration method's probability
    (learn.temperature_scaling), float32."""
    return sigmoid(np.asarray(logits, np.float64) / temperature + bias)


def torch_logits(net, patches: np.ndarray, batch: int = 1024, device: str = "cpu") -> np.ndarray:
    """Logits of a network over (n, p, p) patches, in batches, in eval mode: the one
    inference path (training's validation uses it too)."""
    import torch

    from krocktrav.learn import models

    was_training = net.training
    net.eval()
    out = []
    with torch.no_grad():
        for b in range(0, len(patches), batch):
            x = models.to_input(np.ascontiguousarray(patches[b : b + batch]), torch.device(device))
            out.append(net(x).float().cpu().numpy())
    net.train(was_training)
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def model_file(
    name: str,
    hyperparameters: dict,
    geometry: dict,
    temperature: float,
    calibration: dict,
    net=None,
    forest=None,
    bias: float = 0.0,
) -> dict:
    """The model file's content (torch.save it): loads with `weights_only=True`."""
    import torch

    from krocktrav.learn import baseline

    out = {
        "format": FORMAT,
        "model": name,
        "pixels": int(geometry["pixels"]),
        "hyperparameters": hyperparameters,
        "geometry": geometry,
        "temperature": float(temperature),
        "bias": float(bias),
        "calibration": calibration,
    }
    if forest is not None:
        out["forest_skops"] = torch.frombuffer(bytearray(baseline.dumps(forest)), dtype=torch.uint8)
    else:
        out["state_dict"] = {k: v.detach().cpu() for k, v in net.state_dict().items()}
    out["sha256"] = digest(out)
    return out


def digest(ckpt: dict) -> str:
    """SHA-256 of a model file's content: its metadata (as sorted JSON) and every tensor's
    bytes. torch.load does not check the zip's CRCs, so changed bytes inside a weight would
    otherwise load silently."""
    h = hashlib.sha256()
    meta = {k: v for k, v in ckpt.items() if k not in ("state_dict", "forest_skops", "sha256")}
    h.update(json.dumps(meta, sort_keys=True, default=str).encode())
    tensors = dict(ckpt.get("state_dict", {}))
    if "forest_skops" in ckpt:
        tensors["forest_skops"] = ckpt["forest_skops"]
    for key in sorted(tensors):
        h.update(key.encode())
        h.update(tensors[key].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


def load(path: str | Path, device: str = "auto") -> Predictor:
    """The model file at `path` as a Predictor; a clear error names a missing or bad file.

    Networks run on the GPU when one is present (`device` "auto"), else on the CPU."""
    import pickle

    import torch

    from krocktrav.learn import baseline, models

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: model file does not exist")
    dev = str(models.device(device))
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        if ckpt.get("sha256") != digest(ckpt):
            raise DataError(
                f"{path}: model file checksum mismatch (changed after it was written: "
                "corrupt, or edited by hand); retrain or restore it"
            )
        net = forest = None
        if "forest_skops" in ckpt:
            forest = baseline.loads(ckpt["forest_skops"].numpy().tobytes())
        else:
            net = models.build(ckpt["model"], ckpt["pixels"])
            net.load_state_dict(ckpt["state_dict"])
            net = net.to(dev).to(memory_format=torch.channels_last).eval()
    except DataError:
        raise
    except (
        RuntimeError,
        KeyError,
        OSError,
        EOFError,
        ValueError,
        TypeError,
        pickle.UnpicklingError,
    ) as e:
        raise DataError(f"{path}: not a readable model file ({type(e).__name__}: {e})") from e
    geometry = dict(ckpt.get("geometry") or {"pixels": int(ckpt["pixels"])})
    return Predictor(
        name=ckpt["model"],
        geometry=geometry,
        temperature=float(ckpt.get("temperature", 1.0)),
        net=net,
        hyperparameters=dict(ckpt.get("hyperparameters", {})),
        forest=forest,
        calibration=dict(ckpt.get("calibration", {})),
        device=dev,
        bias=float(ckpt.get("bias", 0.0)),
    )
