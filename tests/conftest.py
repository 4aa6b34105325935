"""Shared test helpers: a copy of the project in a temporary folder and its Snakemake."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# The pose columns docs/formats.md promises in logs/<map>/seed<seed>.parquet, in order.
LOG_COLUMNS = [
    "map",
    "seed",
    "episode",
    "t",
    "x",
    "y",
    "z",
    "qx",
    "qy",
    "qz",
    "qw",
    "roll",
    "pitch",
    "yaw",
    "end_reason",
    "end_s",
]
PROJECT_FILES = [
    "Snakefile",
    "config.yaml",
    "workflow",
    "robots",
    "maps",
    "profiles",
    "envs",
    "tests/maps",
    "tests/configs",
]


def small_config_with(path: str, value) -> dict:
    """The small config (tests/configs/small.yaml) with one dotted key set to `value`."""
    import yaml

    cfg = yaml.safe_load((ROOT / "tests/configs/small.yaml").read_text())
    *parents, last = path.split(".")
    node = cfg
    for p in parents:
        node = node.setdefault(p, {})
    node[last] = value
    return cfg


@pytest.fixture
def installed_wheel(tmp_path: Path) -> Path:
    """Build the package's wheel and install it (no editable link) into a fresh venv
    under `tmp_path` that borrows only this environment's third-party packages (a plain
    path entry after the venv's own site-packages: the editable checkout's finder is not
    loaded). Returns the venv's python."""
    import venv

    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
        + ["-w", str(dist), str(ROOT)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = dist.glob("krocktrav-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run(
        [py, "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    site = next(p for p in sys.path if p.endswith("site-packages"))
    (next((env_dir / "lib").glob("python*/site-packages")) / "borrowed.pth").write_text(site)
    return py


def copy_project(dest: Path) -> Path:
    """The workflow's files (not results/ or .snakemake/) copied under `dest`."""
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", ".snakemake", "results")
    for rel in PROJECT_FILES:
        src = ROOT / rel
        if not src.exists():
            continue
        if src.is_dir():
            shutil.copytree(src, dest / rel, ignore=ignore)
        else:
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


def snakemake(workdir: Path, *args: str, timeout: float = 900) -> subprocess.CompletedProcess:
    """The real Snakemake CLI of this environment, run in `workdir`."""
    return subprocess.run(
        [sys.executable, "-m", "snakemake", *args],
        cwd=workdir,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture(scope="session")
def small_study(tmp_path_factory) -> Path:
    """The small config run to completion once, in a fresh copy of the project.

    Every job runs shadowed (`shadow: minimal`): in a folder holding only its declared
    inputs, so a job that reads a file its rule does not declare fails the whole suite."""
    work = copy_project(tmp_path_factory.mktemp("small_study"))
    result = snakemake(
        work,
        "--cores",
        "2",
        "--configfile",
        "tests/configs/small.yaml",
        "--config",
        "shadow=minimal",
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-5000:]
    return work


# The longest pieces first, each on its own worker under pytest-xdist (pyproject's addopts run
# the suite on every core): the tests on the small study share one build of it (one xdist
# group, so one worker), and the SLURM study runs beside it instead of after it.
_FIRST = ("small_study", "slurm")


def _group(item: pytest.Item) -> str | None:
    if "small_study" in getattr(item, "fixturenames", ()):
        return "small_study"
    if item.path.name == "test_slurm.py":
        return "slurm"
    if "installed_wheel" in getattr(item, "fixturenames", ()):
        return "wheel"  # pip wheel writes build/ in the checkout: one build at a time
    return None


def pytest_collection_modifyitems(config, items: list[pytest.Item]) -> None:
    for item in items:
        if group := _group(item):
            item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda i: _FIRST.index(g) if (g := _group(i)) in _FIRST else len(_FIRST))
