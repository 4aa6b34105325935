"""envs/*.yaml (for conda users) pin exactly what pyproject.toml pins."""

from __future__ import annotations

import re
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


def test_versions_the_docs_name_are_the_pins():
    """A package version quoted in README.md or docs/ ("<name> 1.2.3") is pyproject.toml's
    pin of it, in the dependencies or an extra: the docs are not typed by hand."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pinned = _pins(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        pinned.update(_pins(extra))
    named = re.compile(r"\b(" + "|".join(map(re.escape, pinned)) + r") (\d+\.\d+(?:\.\d+)?)\b")
    found = 0
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for name, version in named.findall(doc.read_text().lower()):
            found += 1
            assert pinned[name].startswith(version), (
                f"{doc.name}: {name} {version}, pinned {pinned[name]}"
            )
    assert found, "the docs name no pinned version (the check would test nothing)"


RULE = re.compile(r"^(?:rule|localrule|checkpoint) (\w+):", re.M)
CONDA = re.compile(r"^    conda:\n\s+\"([^\"]+)\"", re.M)


def _rule_blocks(text: str) -> dict[str, str]:
    """Each rule's name and its text, up to the next rule."""
    starts = list(RULE.finditer(text))
    ends = [m.start() for m in starts[1:]] + [len(text)] * bool(starts)
    return {m.group(1): text[m.start() : end] for m, end in zip(starts, ends, strict=True)}


def test_every_rule_has_a_conda_env_that_exists():
    """Every rule that runs a command names a conda env, and that file exists."""
    checked = 0
    for smk in sorted((ROOT / "workflow/rules").glob("*.smk")):
        for name, block in _rule_blocks(smk.read_text()).items():
            if "    shell:" not in block:
                continue
            envs = CONDA.findall(block)
            assert len(envs) == 1, f"{smk.name}: rule {name} names {len(envs)} conda envs"
            assert (smk.parent / envs[0]).resolve().is_file(), f"{smk.name}: {name}: {envs[0]}"
            checked += 1
    # The rules of the study (every one runs a command): a parse that found none fails.
    assert checked >= 30, checked


# The module a distribution provides, where its import name differs from its pip name.
IMPORT_NAMES = {
    "opencv-python-headless": ["cv2"],
    "pyyaml": ["yaml"],
    "scikit-learn": ["sklearn"],
    "scikit-image": ["skimage"],
    "mcap-protobuf-support": ["mcap_protobuf"],
    "foxglove-sdk": ["foxglove"],
    "pybullet": ["pybullet", "pybullet_utils"],
    "matplotlib": ["matplotlib", "PIL"],  # pillow comes with matplotlib
}


def test_each_rule_env_provides_what_its_command_imports():
    """The conda env of a rule lists every third-party module its command's code imports."""
    import re

    from krocktrav import deps

    for smk in sorted((ROOT / "workflow/rules").glob("*.smk")):
        parts = re.split(r"^rule (\w+):\n", smk.read_text(), flags=re.M)
        for rule, body in zip(parts[1::2], parts[2::2], strict=True):
            env = re.search(r'"\.\./\.\./(envs/\w+\.yaml)"', body)
            command = re.search(r"krocktrav ([a-z-]+)", body)
            assert env and command, f"rule {rule}: a conda env and a krocktrav command"
            deps_ = yaml.safe_load((ROOT / env.group(1)).read_text())["dependencies"]
            pip = next(d["pip"] for d in deps_ if isinstance(d, dict) and "pip" in d)
            provided = set()
            for name in _pins(pip):
                provided |= set(IMPORT_NAMES.get(name, [name.replace("-", "_")]))
            missing = deps.third_party_imports(command.group(1)) - provided
            assert not missing, f"rule {rule}: {env.group(1)} lacks {sorted(missing)}"
