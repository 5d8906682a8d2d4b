"""The process sections' checks that need more than one key's spec: each [[wall]] table's
keys (the keys its kind needs, a mesh's STL file found and read), and which process sections a scene
switches on. Their specs are in :mod:`tibpm.scenes.schema`; the terms they make are built in
:func:`tibpm.scenes.build.process_terms` (where a wall's geometry is checked)."""

from __future__ import annotations

from pathlib import Path

from tibpm.sample.stl_mesh import read_stl
from tibpm.scenes.schema import LIST_SCHEMA, SceneError


def check_list_section(name: str, value, source: str, base: Path) -> list[dict]:
    """A [[name]] section: a list of tables, each key checked; the keys a wall kind needs and
    a mesh's file are checked here too, naming the table (``wall[2].radius``)."""
    schema = LIST_SCHEMA[name]
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise SceneError(f"{name} = {value!r}: expected [[{name}]] tables")
    out = []
    for n, table in enumerate(value):
        checked = {}
        for key, v in table.items():
            if key not in schema:
                raise SceneError(f"unknown key {name}[{n}].{key} = {v!r} in {source}; "
                                 f"[[{name}]] takes: " + ", ".join(schema))
            checked[key] = schema[key].check(f"{name}[{n}].{key}", v)
        if name == "wall":
            checked = _check_wall(n, checked, base)
        out.append(checked)
    return out


def _check_wall(n: int, wall: dict, base: Path) -> dict:
    """Table ``wall[n]`` with the keys its kind needs; a mesh's ``stl`` made an absolute path
    (relative to ``base``, the scene file's folder, else the working directory)."""
    kind = wall.get("kind")
    if kind is None:
        raise SceneError(f"wall[{n}].kind: missing (expected one of "
                         + ", ".join(LIST_SCHEMA["wall"]["kind"].choices) + ")")
    needs = {"cylinder_inside": ("radius",), "cylinder_outside": ("radius",),
             "disc": ("radius",), "rectangle": ("size",), "mesh": ("stl",)}.get(kind, ())
    for key in needs:
        if key not in wall:
            raise SceneError(f"wall[{n}].{key}: missing, a {kind} wall needs it")
    if kind == "mesh":
        path = Path(wall["stl"])
        if not path.is_absolute():
            path = base / path if (base / path).exists() or not path.exists() else path
        if not path.is_file():
            raise SceneError(f"wall[{n}].stl = {wall['stl']!r}: no such file")
        wall["stl"] = str(path.resolve())
        try:   # read now, before Taichi starts: a file that is no STL stops the load
            read_stl(wall["stl"])
        except ImportError as exc:   # neither reader installed: say which to install
            raise SceneError(f"wall[{n}].stl: {exc}") from None
        except Exception as exc:  # any reader's complaint about the file's contents
            raise SceneError(f"wall[{n}].stl = {wall['stl']!r}: not a readable STL file "
                             f"({exc})") from None
    elif "stl" in wall:
        raise SceneError(f"wall[{n}].stl = {wall['stl']!r}: only a mesh wall reads a file")
    return wall


def given_process_sections(sections: dict) -> list[str]:
    """The names of the process sections a scene switches on (for runners that refuse them)."""
    on = {"contacts": "model", "rolling": "friction", "damping": "local", "renewal": "stretch"}
    names = [name for name, key in on.items() if key in sections.get(name, {})]
    if sections.get("breakage"):
        names.append("breakage")
    if sections.get("wall"):
        names.append("wall")
    return names
