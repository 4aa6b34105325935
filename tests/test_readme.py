"""README.md holds exactly two set-up commands, and CI runs the test one."""

from __future__ import annotations

import re

from conftest import ROOT


def _setup_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Set up and run")[1].split("\n## ")[0]
    return re.findall(r"```(?:bash|sh)\n(.+?)\n```", section, re.S)


def test_two_setup_commands_and_ci_runs_the_test_one():
    commands = _setup_commands()
    assert len(commands) == 2, commands
    study, tests = commands
    assert "snakemake --cores all" in study and "pytest" in tests
    ci = (ROOT / ".ci/run").read_text()
    assert tests.strip() in ci


def test_python_api_section_runs(tmp_path, monkeypatch):
    """The README's Python API block, run as written (the shipped model, a plan, and a
    GeoTIFF from a small DEM written here)."""
    import numpy as np
    import rasterio
    from rasterio.transform import Affine

    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API")[1].split("\n## ")[0]
    (code,) = re.findall(r"```python\n(.+?)\n```", section, re.S)
    z = np.fromfunction(lambda r, c: 0.05 * np.sin(c / 15.0), (161, 181)).astype(np.float32)
    with rasterio.open(
        tmp_path / "my_dem.tif",
        "w",
        driver="GTiff",
        width=181,
        height=161,
        count=1,
        dtype="float32",
        crs="EPSG:32632",
        transform=Affine(0.02, 0, 500_000.0, 0, -0.02, 5_200_000.0),
    ) as ds:
        ds.write(z, 1)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, "README.md: Python API", "exec"), scope)
    assert scope["tm"].probability.shape == (16, 81, 121)
    assert scope["path"].status == "path"
    assert (tmp_path / "my_dem_travmap" / "travmap.tif").is_file()
