"""No file a user may have been given is read by anything that can run code.

Records (netCDF), parameter files and scene files (TOML), rheometer files (CSV, text), meshes
(STL), checkpoints (npz) and the sweep's task records are read by the modules below. None of them may import
pickle (or marshal, shelve, dill, cloudpickle, joblib), call ``eval``, ``exec``, ``compile``
or ``__import__``, read with ``allow_pickle=True``, or call a ``read_pickle``/``unsafe_load``:
checked by walking their syntax trees (so a call is found wherever it is, not where a test
happens to reach).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "tibpm"
#: every module that opens a file given on the command line or named in a scene
LOADERS = [*sorted((PACKAGE / "io").glob("*.py")), *sorted((PACKAGE / "analysis").glob("*.py")),
           PACKAGE / "scenes" / "loader.py", PACKAGE / "scenes" / "schema.py",
           PACKAGE / "scenes" / "build.py", PACKAGE / "scenes" / "rerun.py",
           PACKAGE / "sample" / "stl_mesh.py", PACKAGE / "study" / "scene_sweep.py",
           PACKAGE / "study" / "batch_calibrate.py", PACKAGE / "cli" / "main.py",
           PACKAGE / "cli" / "calibrate.py", PACKAGE / "cli" / "calibrate_batch.py",
           PACKAGE / "engine" / "checkpoint.py", PACKAGE / "scenes" / "checkpoints.py"]
CODE_MODULES = {"pickle", "_pickle", "cPickle", "marshal", "shelve", "dill", "cloudpickle",
                "joblib"}
CODE_BUILTINS = {"eval", "exec", "compile", "__import__"}
CODE_METHODS = {"read_pickle", "to_pickle", "unsafe_load", "full_load"}


def code_running_calls(source: str, name: str = "<source>") -> list[str]:
    """``NAME:LINE what`` for every use in ``source`` of something that can run code."""
    found = []
    for node in ast.walk(ast.parse(source, name)):
        line = f"{name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Import):
            found += [f"{line} import {a.name}" for a in node.names
                      if a.name.split(".")[0] in CODE_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.split(".")[0] in CODE_MODULES:
            found.append(f"{line} from {node.module} import")
        elif isinstance(node, ast.Call):
            fn = node.func
            if isinstance(fn, ast.Name) and fn.id in CODE_BUILTINS:
                found.append(f"{line} {fn.id}()")
            elif isinstance(fn, ast.Attribute) and fn.attr in CODE_METHODS:
                found.append(f"{line} .{fn.attr}()")
            found += [f"{line} allow_pickle=True" for k in node.keywords
                      if k.arg == "allow_pickle" and not (isinstance(k.value, ast.Constant)
                                                          and k.value.value is False)]
    return found


def test_the_loaders_are_all_there():
    """A loader moved or renamed must be listed again here, not silently left unchecked."""
    missing = [str(p.relative_to(PACKAGE)) for p in LOADERS if not p.is_file()]
    assert not missing, missing


@pytest.mark.parametrize("path", LOADERS, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_loader_can_run_code(path):
    assert code_running_calls(path.read_text(encoding="utf-8"), path.name) == []


@pytest.mark.parametrize("planted", [
    "import pickle\nrecord = pickle.load(open(path, 'rb'))",
    "from marshal import loads",
    "value = eval(text)",
    "exec(open(scene).read())",
    "data = numpy.load(path, allow_pickle=True)",
    "frame = pandas.read_pickle(path)",
    "import dill.settings",
])
def test_a_planted_call_is_found(planted):
    """The walk finds each kind of call planted in a loader's source."""
    source = (PACKAGE / "io" / "paramfile.py").read_text(encoding="utf-8")
    assert code_running_calls(source + "\n\ndef planted():\n    "
                              + planted.replace("\n", "\n    ") + "\n")
