"""The model that ships with the package: its file and card, the card built from a study's
results, and a wheel installed elsewhere that maps a GeoTIFF with it."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

MODELS = ROOT / "workflow" / "krocktrav" / "models"


def test_shipped_model_is_small_checksummed_and_its_card_agrees():
    """The shipped file loads (its checksum verified), is the one-pass network, is small,
    and its card states its geometry, calibration and checksum; test AUCs with intervals."""
    import torch

    from krocktrav import models
    from krocktrav.learn import predictor

    path = models.default_model()
    assert path.stat().st_size < 1_000_000  # ~25k parameters
    pred = models.load("cpu")
    assert pred.name == "onepass" and hasattr(pred.net, "dense_logits")
    assert sum(p.numel() for p in pred.net.parameters()) < 100_000
    card = models.card()
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    assert card["content_sha256"] == ckpt["sha256"] == predictor.digest(ckpt)
    assert card["file_bytes"] == path.stat().st_size
    assert card["patch_geometry"] == pred.geometry
    assert card["calibration"]["temperature"] == pytest.approx(pred.temperature)
    t = card["test"]
    lo, hi = t["auc_mean_95"]
    assert 0.5 < lo <= t["auc_mean"] <= hi <= 1.0
    assert t["maps_in_mean"] >= 5 and len(card["training"]["maps"]) >= 10
    md = (MODELS / "onepass.card.md").read_text()
    assert f"{t['auc_mean']:.3f}" in md and "| test map | AUC |" in md


def test_card_is_built_from_the_study_files(small_study, tmp_path):
    """ship-model on a finished study: the model copied byte for byte, every number of the
    card read from the study's files (models.csv, <map>.json, train.parquet)."""
    import pandas as pd

    from krocktrav.files import read_parquet
    from krocktrav.learn import predictor, ship

    res = small_study / "results/small"
    out = tmp_path / "models"
    r = subprocess.run(
        [sys.executable, "-m", "krocktrav", "ship-model", "--results", str(res)]
        + ["--point", "p0", "--out-dir", str(out)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert (out / "onepass.pt").read_bytes() == (res / "models/p0/model.pt").read_bytes()
    assert predictor.load(out / "onepass.pt").name == "cnn"
    card = json.loads((out / "onepass.card.json").read_text())
    row = pd.read_csv(res / "evaluation/models.csv").set_index("model_name").loc["p0"]
    assert card["test"]["auc_mean"] == pytest.approx(row["test_auc_mean"])
    assert card["test"]["auc_mean_95"] == pytest.approx(
        [row["test_auc_mean_lo"], row["test_auc_mean_hi"]]
    )
    for name, m in card["test"]["per_map"].items():
        e = json.loads((res / f"evaluation/{name}.json").read_text())["models"]["p0"]
        assert m["auc"] == pytest.approx(e["auc"]) or (m["auc"] is None and np.isnan(e["auc"]))
    maps = sorted(read_parquet(res / "dataset/train.parquet", columns=["map"])["map"].unique())
    assert card["training"]["maps"] == maps
    assert card == ship.build_card(res, "p0") | {"file_bytes": card["file_bytes"]}
    # No one-pass point in the small sweep: the default refuses, naming the folder.
    r = subprocess.run(
        [sys.executable, "-m", "krocktrav", "ship-model", "--results", str(res)]
        + ["--out-dir", str(tmp_path / "none")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "no sweep point trained model 'onepass'" in r.stderr


@pytest.mark.slow
def test_installed_wheel_maps_a_geotiff_with_the_shipped_model(tmp_path, installed_wheel):
    """Build the wheel, install it (no editable link) into a fresh venv that borrows only
    the third-party packages, then in a folder with no repository: the shipped model
    loads from the installed package and `krocktrav travmap dem.tif` writes a GeoTIFF."""
    py = installed_wheel
    work = tmp_path / "elsewhere"
    work.mkdir()
    import rasterio
    from rasterio.transform import Affine

    z = np.fromfunction(lambda r, c: 0.1 * np.sin(r / 9.0) + 0.002 * c, (201, 221), dtype=float)
    with rasterio.open(
        work / "my_dem.tif",
        "w",
        driver="GTiff",
        width=221,
        height=201,
        count=1,
        dtype="float32",
        crs="EPSG:32632",
        transform=Affine(0.02, 0, 500_000.0, 0, -0.02, 5_200_000.0),
        nodata=-9999.0,
    ) as ds:
        ds.write(z.astype(np.float32), 1)
    probe = """
import krocktrav
from krocktrav import models
assert "site-packages" in krocktrav.__file__ and "/workflow/" not in krocktrav.__file__
path = models.default_model()
assert "site-packages" in str(path), path
print(models.load("cpu").name, models.card()["test"]["auc_mean"])
"""
    out = subprocess.run([py, "-c", probe], cwd=work, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.startswith("onepass ")
    cli = py.parent / "krocktrav"
    r = subprocess.run(
        [cli, "travmap", "my_dem.tif", "--headings", "8"],
        cwd=work,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    tif = work / "my_dem_travmap" / "travmap.tif"
    with rasterio.open(tif) as ds:
        assert ds.crs.to_epsg() == 32632 and ds.count == 8 + 2
        values = ds.read(9)  # the minimum over headings
        assert np.isfinite(values).any() and np.nanmax(values) <= 1.0
    info = json.loads((tif.parent / "travmap.json").read_text())
    assert "site-packages" in info["model"]["file"] and info["model"]["name"] == "onepass"
