"""The trained model that ships with the package: the default study's one-pass network.

`onepass.pt` is a model file like any study's (learn.predictor: checksummed, with its
patch geometry and calibration); `onepass.card.json` and `onepass.card.md` are its model
card, built from the study's result files by `krocktrav ship-model` (learn.ship), never
typed by hand. `krocktrav travmap` uses it when no --model is given.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from krocktrav.errors import MissingFileError

MODEL = "onepass.pt"
CARD = "onepass.card.json"


def _path(name: str) -> Path:
    return Path(str(resources.files(__name__) / name))


def default_model() -> Path:
    """The shipped model file; a clear error if this install lacks it."""
    path = _path(MODEL)
    if not path.is_file():
        raise MissingFileError(
            f"{path}: no model ships with this install; give --model, or refresh it from a "
            "finished study: snakemake ship_model"
        )
    return path


def card() -> dict:
    """The shipped model's card (training maps, geometry, calibration, test AUCs)."""
    from krocktrav.files import read_json

    return read_json(_path(CARD))


def load(device: str = "auto"):
    """The shipped model as a learn.predictor.Predictor."""
    from krocktrav.learn import predictor

    return predictor.load(default_model(), device)
