"""Which package modules each CLI command runs: the `code` inputs of its workflow rule.

Read from the source with `ast` (nothing is imported): the command's handler in
commands.py (cli.py says which handler runs which command), the package modules it
imports, and everything those import in turn, module-level and inside functions (lazy
imports included). Listing these files as a rule's inputs makes Snakemake rerun the rule
when any of them changes (inputs are checksummed: touching a file is not editing it).
cli.py and commands.py themselves are left out: they only parse arguments and hand them
on, and a changed command line is a changed shell command, which Snakemake tracks on its
own.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import json
from pathlib import Path

PACKAGE = "krocktrav"
ROOT = Path(__file__).resolve().parent


def _module_file(name: str) -> Path | None:
    """The file of a package module or subpackage named `krocktrav.a.b` (None if neither)."""
    parts = name.split(".")[1:]
    if not parts:
        return ROOT / "__init__.py"
    rel = Path(*parts)
    for cand in (ROOT / rel.with_suffix(".py"), ROOT / rel / "__init__.py"):
        if cand.is_file():
            return cand
    return None


def _statements(nodes: list[ast.AST]):
    """Every statement, nested ones included (imports are statements: walking only the
    statement lists skips the expressions, most of a tree)."""
    for node in nodes:
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            yield from _statements(getattr(node, field, None) or [])


def _imports(tree: ast.AST) -> set[str]:
    """Package modules a syntax tree imports (`from krocktrav.x import y` may name module y)."""
    out: set[str] = set()
    for node in _statements(tree.body if isinstance(tree, ast.Module) else [tree]):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == PACKAGE}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] != PACKAGE:
                continue
            out.add(node.module)
            out |= {
                f"{node.module}.{a.name}"
                for a in node.names
                if _module_file(f"{node.module}.{a.name}")
            }
    return out


def _with_parents(name: str) -> set[str]:
    parts = name.split(".")
    return {".".join(parts[:k]) for k in range(1, len(parts) + 1)}


@functools.cache
def _file_imports(f: Path) -> frozenset[str]:
    # Each file is parsed once per process: the Snakefile asks for ~30 closures that share
    # most of their modules, and every shadowed or cluster job parses the Snakefile again.
    return frozenset(_imports(ast.parse(f.read_text(), str(f))))


@functools.cache
def _closure(module: str) -> frozenset[Path]:
    seen: set[str] = set()
    todo = list(_with_parents(module))
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        f = _module_file(name)
        if f is None:
            continue
        for imp in _file_imports(f):
            todo.extend(_with_parents(imp) - seen)
    files = {_module_file(n) for n in seen}
    # The command line itself (see the module docstring) is never a rule's code input.
    command_line = {ROOT / "cli.py", ROOT / "commands.py"}
    return frozenset(f for f in files if f is not None and f not in command_line)


@functools.cache
def _handlers() -> dict[str, ast.FunctionDef]:
    """CLI command name -> its handler function in commands.py, from cli.py's
    `cmd("name", commands.handler, ...)` (parsed once; callers only read the trees)."""
    handlers = ast.parse((ROOT / "commands.py").read_text())
    funcs = {n.name: n for n in handlers.body if isinstance(n, ast.FunctionDef)}
    out = {}
    for node in ast.walk(ast.parse((ROOT / "cli.py").read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id == "cmd"
            and len(node.args) >= 2
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[1], ast.Attribute)
            and isinstance(node.args[1].value, ast.Name)
            and node.args[1].value.id == "commands"
        ):
            out[node.args[0].value] = funcs[node.args[1].attr]
    return out


def cache_clear() -> None:
    """Forget what was parsed (after the sources or ROOT changed)."""
    global _disk
    _disk = None
    for f in (_file_imports, _closure, _handlers, _command_files):
        f.cache_clear()


# command -> its modules (paths relative to ROOT), from use_cache's file; None: parse.
_disk: dict[str, list[str]] | None = None


def source_digest() -> str:
    """SHA-1 of the package's Python sources (names and bytes): what the closures read."""
    h = hashlib.sha1()
    for f in sorted(ROOT.rglob("*.py")):
        h.update(f"{f.relative_to(ROOT)}\0{f.stat().st_size}\0".encode())
        h.update(f.read_bytes())
    return h.hexdigest()


def use_cache(path: str | Path) -> None:
    """Answer command_modules from the JSON file `path` while the sources are the ones it
    was computed from (source_digest), computing and writing it otherwise. Every Snakemake
    process parses the Snakefile, a shadowed or cluster job's too: reading the package's
    ~90 files and one JSON costs ~10 ms where parsing them costs ~0.6 CPU-s."""
    global _disk
    path, digest = Path(path), source_digest()
    try:
        data = json.loads(path.read_text())
        if data["digest"] == digest:
            _disk = data["commands"]
            return
    except (OSError, ValueError, KeyError, TypeError):
        pass
    from krocktrav.errors import WriteError
    from krocktrav.files import write_json  # numpy: only when (re)writing

    rel = {c: [str(Path(f).relative_to(ROOT)) for f in _command_files(c)] for c in commands()}
    try:
        write_json(path, {"digest": digest, "commands": rel})
    except WriteError:
        pass  # a read-only folder, or another process writing it: this one goes on parsed
    _disk = rel


def commands() -> list[str]:
    """Every CLI command."""
    return sorted(_handlers())


def command_modules(command: str) -> list[str]:
    """Sorted paths of every package module that `krocktrav <command>` may run."""
    known = _disk if _disk is not None else _handlers()
    if command not in known:
        raise KeyError(f"krocktrav has no command '{command}'; it has {sorted(known)}")
    if _disk is not None:
        return [str(ROOT / f) for f in _disk[command]]
    return list(_command_files(command))


def handler_imports(command: str) -> list[str]:
    """The package modules the handler of `krocktrav <command>` imports itself: what a job
    of it loads before it does any work (their module-level imports in turn)."""
    return sorted(_imports(_handlers()[command]))


@functools.cache
def _command_files(command: str) -> tuple[str, ...]:
    files: set[Path] = set()
    for module in _imports(_handlers()[command]):
        files |= _closure(module)
    return tuple(sorted(str(f) for f in files))


def third_party_imports(command: str) -> set[str]:
    """Top-level names of the non-standard-library modules `krocktrav <command>` may import
    (e.g. 'numpy', 'cv2'): what the conda env of its rule must provide."""
    import sys

    out: set[str] = set()
    for f in command_modules(command):
        for node in ast.walk(ast.parse(Path(f).read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            out |= {n.split(".")[0] for n in names}
    return {n for n in out if n != PACKAGE and n not in sys.stdlib_module_names}
