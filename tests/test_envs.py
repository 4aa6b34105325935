"""envs/*.yaml (for conda users) pin exactly what pyproject.toml pins."""

from __future__ import annotations

import tomllib

import yaml

from conftest import ROOT


def _pins(requirements: list[str]) -> dict[str, str]:
    out = {}
    for r in requirements:
        if "==" in r:
            name, version = r.split("==")
            out[name.strip().lower()] = version.strip()
    return out


def test_env_pins_equal_pyproject_pins():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pinned = _pins(project["dependencies"])
    assert len(pinned) == len(project["dependencies"]), "every dependency is pinned with =="
    envs = sorted((ROOT / "envs").glob("*.yaml"))
    assert envs
    for env in envs:
        deps = yaml.safe_load(env.read_text())["dependencies"]
        pip = next(d["pip"] for d in deps if isinstance(d, dict) and "pip" in d)
        for name, version in _pins(pip).items():
            assert name in pinned, f"{env.name}: {name} is not a dependency in pyproject.toml"
            assert version == pinned[name], f"{env.name}: {name}=={version} != {pinned[name]}"
        assert "python=3.11" in deps


def test_every_rule_has_a_conda_env_that_exists():
    for smk in (ROOT / "workflow/rules").glob("*.smk"):
        text = smk.read_text()
        for line in text.splitlines():
            if line.strip().startswith('"../../envs/'):
                assert (smk.parent / line.strip().strip('"')).resolve().exists(), line
