"""Imports run one way through tibpm's layers, and no module imports itself back through
others. Every import is read with ``ast`` (those inside functions too, which the module-level
import graph does not show), relative ones resolved.

Layer order, lowest first (a module may import its own layer and those below it):
``runtime`` → ``laws`` → ``sample`` → ``mechanics`` → ``engine`` → ``io`` → ``analysis`` →
``scenes`` → ``study`` → ``cli``."""

from __future__ import annotations

import ast
from pathlib import Path

import tibpm

PACKAGE = Path(tibpm.__file__).parent
LAYERS = ("runtime", "laws", "sample", "mechanics", "engine", "io", "analysis", "scenes",
          "study", "cli")


def module_files(root: Path = PACKAGE) -> dict[str, Path]:
    """Dotted module name → file, for every ``.py`` under ``root`` (a package's ``__init__``
    named as the package)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports_of(name: str, path: Path, known: set[str]) -> set[str]:
    """The tibpm modules (of ``known``) that module ``name`` at ``path`` imports anywhere in its
    body; ``from P import m`` counts as an import of ``P.m`` when that is a module."""
    is_package = path.name == "__init__.py"
    tree = ast.parse(path.read_text("utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for alias in node.names:
                full = f"{mod}.{alias.name}"
                out.add(full if full in known else mod)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m in known and m != name}


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    files = module_files(root)
    return {name: imports_of(name, path, set(files)) for name, path in files.items()}


def layer_of(module: str) -> int:
    """The rank of a module's layer in :data:`LAYERS` (the package ``tibpm`` itself: −1)."""
    parts = module.split(".")
    if len(parts) == 1:
        return -1
    return LAYERS.index(parts[1])


def wrong_way(graph) -> list[str]:
    """Every import of a module from a higher layer, as "a → b"."""
    return sorted(f"{a} → {b}" for a, targets in graph.items() for b in targets
                  if layer_of(b) > layer_of(a))


def cycles(graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_every_module_belongs_to_a_layer():
    stray = [m for m in module_files() if m.count(".") >= 1 and m.split(".")[1] not in LAYERS]
    assert not stray, f"modules outside the layers {LAYERS}: {stray}"


def test_only_runtime_and_init_at_the_package_root():
    loose = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert loose == ["__init__.py", "runtime.py"], loose


def test_no_two_modules_share_a_file_name():
    names = {}
    for path in PACKAGE.rglob("*.py"):
        if path.name not in ("__init__.py", "base.py"):
            names.setdefault(path.name, []).append(str(path.relative_to(PACKAGE)))
    twice = {k: v for k, v in names.items() if len(v) > 1}
    assert not twice, twice


#: the longest function the floors above the engine may hold (lines, docstring included)
MAX_FUNCTION_LINES = 80


def test_no_function_over_80_lines_in_scenes_or_study():
    """The scene runners and the study layer read as short steps (planted: the rheometer's
    frequency loop inlined into its run again, 84 lines, fails)."""
    long = []
    for layer in ("scenes", "study"):
        for path in sorted((PACKAGE / layer).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    lines = node.end_lineno - node.lineno + 1
                    if lines > MAX_FUNCTION_LINES:
                        long.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {node.name} "
                                    f"({lines} lines)")
    assert not long, long


def test_imports_go_down_the_layers():
    assert wrong_way(import_graph()) == []


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_a_planted_wrong_way_import_and_cycle_are_caught(tmp_path):
    """The checks on a copy of the package with one import added inside a function of the
    engine: ``tibpm.engine.catalog`` importing the scene loader."""
    import shutil

    copy = tmp_path / "tibpm"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__", "*.ipynb"))
    catalog = copy / "engine" / "catalog.py"
    catalog.write_text(catalog.read_text("utf-8")
                       + "\n\ndef _planted():\n    from tibpm.scenes.loader import load_scene\n")
    graph = import_graph(copy)
    added = set(wrong_way(graph)) - set(wrong_way(import_graph()))
    assert added == {"tibpm.engine.catalog → tibpm.scenes.loader"}
    assert any("tibpm.engine.catalog" in c for c in cycles(graph))
