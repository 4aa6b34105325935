"""The package as a unit: every rule's code inputs are its command's import closure, and
a built wheel (not only the editable checkout) holds its schema and robot model."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT
from krocktrav import deps

RULES = ROOT / "workflow" / "rules"


def _rule_blocks() -> dict[str, str]:
    blocks = {}
    for smk in sorted(RULES.glob("*.smk")):
        parts = re.split(r"^rule (\w+):\n", smk.read_text(), flags=re.M)
        blocks |= dict(zip(parts[1::2], parts[2::2], strict=True))
    return blocks


def test_every_rule_runs_one_command_and_lists_its_import_closure():
    blocks = _rule_blocks()
    assert len(blocks) >= 10
    for rule, body in blocks.items():
        commands = set(re.findall(r'"(?:\{params\.malloc\} )?krocktrav ([a-z-]+)', body))
        assert len(commands) == 1, f"rule {rule} runs {commands}: one CLI command per rule"
        (command,) = commands
        assert f'code=code("{command}")' in body, f"rule {rule}: code inputs of {command}"


@pytest.mark.parametrize("command", deps.commands())
def test_closure_covers_what_the_command_imports(command):
    """Import the command's handler modules for real: every package module that ends up in
    sys.modules must be in the closure the rule lists (cli.py aside)."""
    closure = set(deps.command_modules(command))
    probe = f"""
import ast, json, sys
from krocktrav import deps
h = deps._handlers()[{command!r}]
for node in ast.walk(h):
    if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("krocktrav"):
        __import__(node.module, fromlist=[a.name for a in node.names])
mods = [m.__file__ for n, m in sys.modules.items()
        if n.startswith("krocktrav") and getattr(m, "__file__", None)]
print(json.dumps(mods))
"""
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = {str(Path(f).resolve()) for f in json.loads(out.stdout)}
    loaded -= {str((ROOT / "workflow/krocktrav/deps.py").resolve())}
    missing = loaded - {str(Path(f).resolve()) for f in closure}
    assert not missing, f"krocktrav {command} imports {sorted(missing)} beyond its rule's code"


def _package_copy(tmp_path: Path) -> Path:
    pkg = tmp_path / "krocktrav"
    for f in (ROOT / "workflow/krocktrav").rglob("*.py"):
        dest = pkg / f.relative_to(ROOT / "workflow/krocktrav")
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(f.read_text())
    return pkg


def test_closure_follows_a_new_import(tmp_path, monkeypatch):
    """Adding an import to a module adds the imported module to every command using it."""
    pkg = _package_copy(tmp_path)
    poses = pkg / "data/poses.py"
    poses.write_text(poses.read_text() + "\nfrom krocktrav.learn import metrics  # noqa\n")
    monkeypatch.setattr(deps, "ROOT", pkg)
    deps.cache_clear()
    try:
        assert str(pkg / "learn/metrics.py") in deps.command_modules("poses")
    finally:
        deps.cache_clear()


def test_cached_closures_are_the_parsed_ones_until_a_source_changes(tmp_path, monkeypatch):
    """The Snakefile's cache of the closures (deps.use_cache) answers what parsing answers,
    from the file alone while the sources are unchanged, and again after an edit."""
    pkg = _package_copy(tmp_path)
    monkeypatch.setattr(deps, "ROOT", pkg)
    cache = tmp_path / "state/deps.json"
    try:
        deps.cache_clear()
        parsed = {c: deps.command_modules(c) for c in deps.commands()}
        deps.cache_clear()
        deps.use_cache(cache)  # computes and writes
        assert {c: deps.command_modules(c) for c in parsed} == parsed
        deps.cache_clear()
        monkeypatch.setattr(deps, "_command_files", None)  # a hit parses nothing
        deps.use_cache(cache)
        assert {c: deps.command_modules(c) for c in parsed} == parsed
        with pytest.raises(KeyError, match="no command 'nope'"):
            deps.command_modules("nope")
        monkeypatch.undo()
        monkeypatch.setattr(deps, "ROOT", pkg)
        poses = pkg / "data/poses.py"
        poses.write_text(poses.read_text() + "\nfrom krocktrav.learn import metrics  # noqa\n")
        deps.cache_clear()
        deps.use_cache(cache)  # the digest differs: parsed again, and written
        assert str(pkg / "learn/metrics.py") in deps.command_modules("poses")
        assert json.loads(cache.read_text())["digest"] == deps.source_digest()
    finally:
        deps.cache_clear()


@pytest.mark.slow
def test_wheel_holds_schema_and_robot(tmp_path, installed_wheel):
    """Build the wheel, install it (no editable link) into a clean venv that borrows only
    the third-party packages, then validate a config and load the robot from it."""
    py = installed_wheel
    work = tmp_path / "elsewhere"
    work.mkdir()
    probe = """
import krocktrav, pybullet
from pybullet_utils.bullet_client import BulletClient
from krocktrav import config
from krocktrav.sim import body, robot
assert "site-packages" in krocktrav.__file__ and "/workflow/" not in krocktrav.__file__
cfg = config.validate({"maps": {"train": ["a"], "test": ["b"]}})
c = BulletClient(pybullet.DIRECT)
k = robot.Krock(c, cfg["robot"]["urdf"])
print(krocktrav.__file__, len(k.joint_names), body.body_geometry(cfg["robot"]["urdf"])["length_m"])
"""
    out = subprocess.run([py, "-c", probe], cwd=work, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    assert " 18 " in out.stdout


def test_handler_imports_are_what_a_job_loads_before_its_work():
    """benchmarks/stage_cost.py times each rule's start-up by importing these."""
    assert deps.handler_imports("poses") == ["krocktrav.data", "krocktrav.data.poses"]
    assert "krocktrav.learn.train" in deps.handler_imports("train")
    # The closure holds every module that may run; the handler's own imports are the start.
    closure = set(deps.command_modules("train"))
    assert str(ROOT / "workflow/krocktrav/learn/train.py") in closure
    with pytest.raises(KeyError):
        deps.handler_imports("no-such-command")
