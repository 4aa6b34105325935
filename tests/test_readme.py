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
