"""A trained model as every later stage sees it: patches in, probabilities out.

The model file (`models/selected/model.pt`, or any point's `model.pt`) holds the network's
name and weights, the patch geometry it was trained on and its probability calibration
(a temperature; 1 until calibration is fitted). Evaluation, traversability maps,
explanations and planning load it with `load` and never branch on the model's name.
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from krocktrav.errors import DataError, MissingFileError

# Geometry keys a patch must agree on with the model (docs/patches.md).
GEOMETRY_KEYS = ("pixels", "resolution_m", "behind_m", "ahead_m", "pose_row", "pose_col")


@dataclass
class Predictor:
    name: str
    geometry: dict
    temperature: float = 1.0
    net: object = None  # torch.nn.Module for the CNNs
    hyperparameters: dict = field(default_factory=dict)

    def logits(self, patches: np.ndarray, batch: int = 512) -> np.ndarray:
        """Uncalibrated logits of (n, p, p) float32 patches (heights relative to the pose)."""
        import torch

        from krocktrav.learn import models

        self.net.eval()
        out = []
        with torch.no_grad():
            for b in range(0, len(patches), batch):
                out.append(self.net(models.to_input(patches[b : b + batch])).numpy())
        return np.concatenate(out) if out else np.zeros(0, np.float32)

    def predict(self, patches: np.ndarray, batch: int = 512) -> np.ndarray:
        """Calibrated traversability probabilities of (n, p, p) patches."""
        return 1.0 / (1.0 + np.exp(-self.logits(patches, batch) / self.temperature))

    def check_geometry(self, geometry: dict, source: str) -> None:
        """Refuse patches cut with another geometry than the model's (naming `source`)."""
        diff = {
            k: (self.geometry.get(k), geometry.get(k))
            for k in GEOMETRY_KEYS
            if k in self.geometry and self.geometry.get(k) != geometry.get(k)
        }
        if diff:
            raise DataError(f"{source}: patch geometry differs from the model's: {diff}")


def load(path: str | Path) -> Predictor:
    """The model file at `path` as a Predictor; a clear error names a missing or bad file."""
    import torch

    from krocktrav.learn import models

    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: model file does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        net = models.build(ckpt["model"], ckpt["pixels"]).to(memory_format=torch.channels_last)
        net.load_state_dict(ckpt["state_dict"])
    except (RuntimeError, KeyError, OSError, EOFError, pickle.UnpicklingError) as e:
        raise DataError(f"{path}: not a readable model file ({type(e).__name__}: {e})") from e
    geometry = dict(ckpt.get("geometry") or {"pixels": int(ckpt["pixels"])})
    return Predictor(
        ckpt["model"],
        geometry,
        float(ckpt.get("temperature", 1.0)),
        net.eval(),
        dict(ckpt.get("hyperparameters", {})),
    )
