"""Imports run one way between the scene loader and the scene runners: the runners and what
they import (``tibpm/scenes/*.py``) never import the loader (``tibpm.scenes.loader``,
``tibpm.scenes.rerun``) nor one another; what the scenes share lives in
``tibpm/scenes/build.py``, the plate scenes' in ``rheometer_slab.py``."""

import ast
from pathlib import Path

import tibpm

SCENES = Path(tibpm.__file__).parent / "scenes"
LOADER = ("tibpm.scenes.loader", "tibpm.scenes.rerun")


def _imported_modules(path: Path) -> set[str]:
    """Absolute names of the tibpm modules that ``path`` imports (relative imports resolved)."""
    tree = ast.parse(path.read_text("utf-8"))
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = ["tibpm", "scenes"][: 2 - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_runners_import_neither_the_loader_nor_one_another():
    from tibpm.scenes import RUNNERS

    runners = {f"tibpm.scenes.{name}" for name in RUNNERS}
    for path in sorted(SCENES.glob("*.py")):
        if path.name == "__init__.py" or f"tibpm.scenes.{path.stem}" in LOADER:
            continue
        mods = _imported_modules(path)
        loader = sorted(mods & set(LOADER))
        assert not loader, f"{path.name} imports the loader {loader}"
        others = (mods & runners) - {f"tibpm.scenes.{path.stem}"}
        assert not others, f"{path.name} imports the runner(s) {sorted(others)}"


def test_the_check_sees_a_runner_import(tmp_path):
    bad = tmp_path / "x.py"
    bad.write_text("from .oscillatory_shear import Rheometer\nfrom .loader import load_scene\n")
    mods = _imported_modules(bad)
    assert "tibpm.scenes.oscillatory_shear" in mods and "tibpm.scenes.loader" in mods
