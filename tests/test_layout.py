"""The package's shape: no import cycles between its modules (lazy imports inside
functions count), and no module longer than the house allows."""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

from conftest import ROOT

PACKAGE = ROOT / "workflow/krocktrav"
MAX_LINES = 450


def _modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        parts = p.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package modules `name` imports anywhere in its file (module level, inside
    functions, under TYPE_CHECKING), each as the deepest module the import names."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [module] + [f"{module}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name and not name.startswith(t + "."):  # not its own packages
                found.add(t)
    return found


def test_no_import_cycles():
    modules = _modules()
    graph = {name: _imports(name, path, modules) for name, path in modules.items()}
    assert sum(map(len, graph.values())) > 100, "the parse found almost no imports"
    try:
        tuple(TopologicalSorter(graph).static_order())
    except CycleError as e:
        raise AssertionError(f"import cycle: {' -> '.join(e.args[1])}") from None


def test_the_cycle_check_sees_a_lazy_import(tmp_path):
    """The check above fails on a cycle made only by an import inside a function."""
    a = "def f():\n    from krocktrav.b import g\n"
    modules = {"krocktrav.a": tmp_path / "a.py", "krocktrav.b": tmp_path / "b.py"}
    modules["krocktrav.a"].write_text(a)
    modules["krocktrav.b"].write_text("from krocktrav.a import f\n")
    graph = {n: _imports(n, p, modules) for n, p in modules.items()}
    assert graph == {"krocktrav.a": {"krocktrav.b"}, "krocktrav.b": {"krocktrav.a"}}
    try:
        tuple(TopologicalSorter(graph).static_order())
        raise AssertionError("no cycle found")
    except CycleError:
        pass


def test_no_module_is_over_the_house_length():
    long = {
        str(p.relative_to(ROOT)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert not long, f"modules over {MAX_LINES} lines: {long}"
