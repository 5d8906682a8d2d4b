"""Scene files: strict TOML parsing and validation, before Taichi starts.

A scene file names its runner (``scene = "oscillatory_shear"``) and holds the sections
``packing``, ``material``, ``bonds``, ``law``, ``time`` and ``run``. Every key is checked
against the runner's schema: an unknown key, a wrong type or a non-physical value raises
:class:`SceneError` with the dotted key and the value, and nothing is silently defaulted from a
typo. Values not given come from the runner's defaults (its packaged scene file).
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .laws.base import INTEGRATORS
from .laws.registry import law_class, law_names

SCENE_DIR = Path(__file__).parent / "scenes"


class SceneError(ValueError):
    """A scene file or override that cannot be run; the message names the key and value."""


# ----------------------------------------------------------------------------- value specs
@dataclass
class Spec:
    """What one key accepts. kind: float, int, bool, str, floats, ints; plus bounds."""

    kind: str
    doc: str = ""
    unit: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()
    length: int | None = None
    optional: bool = False
    finite: bool = True

    def check(self, key: str, value):
        def bad(why):
            return SceneError(f"{key} = {value!r}: {why}")

        if self.kind in ("floats", "ints"):
            if not isinstance(value, list):
                value = [value] if self.length is None else value
            if not isinstance(value, list):
                raise bad(f"expected a list of {self.length or 'some'} numbers")
            if self.length is not None and len(value) != self.length:
                raise bad(f"expected a list of {self.length} numbers")
            if not value:
                raise bad("expected a non-empty list")
            scalar = Spec("float" if self.kind == "floats" else "int", gt=self.gt, ge=self.ge,
                          lt=self.lt, le=self.le, finite=self.finite)
            return [scalar.check(f"{key}[{n}]", v) for n, v in enumerate(value)]
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise bad("expected true or false")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise bad("expected a string")
            if self.choices and value not in self.choices:
                raise bad("expected one of " + ", ".join(map(repr, self.choices)))
            return value
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise bad("expected an integer")
        elif self.kind == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise bad("expected a number")
            value = float(value)
            if math.isnan(value) or (self.finite and math.isinf(value)):
                raise bad("expected a finite number")
        for bound, op, text in ((self.gt, lambda a, b: a > b, ">"),
                                (self.ge, lambda a, b: a >= b, "≥"),
                                (self.lt, lambda a, b: a < b, "<"),
                                (self.le, lambda a, b: a <= b, "≤")):
            if bound is not None and not op(value, bound):
                raise bad(f"expected a value {text} {bound:g}" + (f" {self.unit}" if self.unit else ""))
        return value


COMMON_SCHEMA: dict[str, dict[str, Spec]] = {
    "packing": {
        "kind": Spec("str", "lattice or random packing", choices=("cubic", "fcc", "random")),
        "cells": Spec("ints", "particles (cubic) or unit cells (fcc) along x, y, z", ge=1,
                      length=3),
        "radius": Spec("float", "particle radius (mean, for random packings)", "m", gt=0),
        "radius_std": Spec("float", "standard deviation of the radius (random packing)", "m",
                           ge=0),
        "box": Spec("floats", "box size of a random packing", "m", gt=0, length=3),
        "solid_fraction": Spec("float", "target solid fraction (random packing)", gt=0,
                               lt=0.74),
        "seed": Spec("int", "random seed", ge=0),
    },
    "material": {
        "density": Spec("float", "particle density", "kg/m³", gt=0),
    },
    "bonds": {
        "lambda": Spec("float", "increased-radii factor λ of the bond rule", ge=1.0),
        "radius_mode": Spec("str", "bond radius rule", choices=("area_matched", "fraction")),
        "radius_fraction": Spec("float", "bond radius / smaller particle radius", gt=0, le=1),
        "alpha": Spec("float", "tangential factor α on every k and μ", gt=0),
        "tangential": Spec("bool", "shear force in the bonds"),
        "moments": Spec("bool", "bending and twisting moments in the bonds"),
    },
    "law": {  # the meta keys; each law's parameter keys come from its schema (tibpm.laws)
        "name": Spec("str", "bond law (a name registered in tibpm.laws)"),
        "file": Spec("str", "TOML parameter file with law and [params] (overrides the keys here)"),
        "integrator": Spec("str", "law update", choices=("auto",) + INTEGRATORS),
    },
    "time": {
        "safety_factor": Spec("float", "Δt = safety_factor × critical estimate", gt=0),
    },
    "gravity": {
        "g": Spec("floats", "gravitational acceleration; absent: no gravity", "m/s²",
                  length=3),
    },
}
LAW_META_KEYS = ("name", "file", "integrator")


@dataclass
class Scene:
    """A validated scene: runner name, sections as plain dicts, and where it came from."""

    runner: str
    description: str
    sections: dict
    source: str
    law_name: str = ""
    law_params: dict = field(default_factory=dict)

    def __getitem__(self, section):
        return self.sections[section]

    def to_toml(self) -> str:
        """The full parsed scene as TOML text (for records and ``scene describe``)."""
        lines = [f'scene = "{self.runner}"', f"description = {_toml_value(self.description)}"]
        for name, sec in self.sections.items():
            lines.append(f"\n[{name}]")
            for k, v in sec.items():
                lines.append(f"{k} = {_toml_value(v)}")
        return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return str(v)


# ----------------------------------------------------------------------------- lookup
def runner_registry():
    from .scenes import RUNNERS

    return RUNNERS


def packaged_scenes() -> dict[str, Path]:
    return {p.stem: p for p in sorted(SCENE_DIR.glob("*.toml"))}


def find_scene(name_or_path: str) -> Path:
    """A path as given, else ``scenes/NAME.toml`` in the working directory, else the scene
    packaged with tibpm."""
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise SceneError(f"scene file {str(p)!r} does not exist")
        return p
    local = Path("scenes") / f"{name_or_path}.toml"
    if local.exists():
        return local
    packaged = packaged_scenes()
    if name_or_path in packaged:
        return packaged[name_or_path]
    raise SceneError(f"scene {name_or_path!r} not found (looked for {local} and packaged "
                     f"scenes: {', '.join(packaged) or 'none'})")


def parse_override(text: str) -> tuple[str, object]:
    """``section.key=value`` with a TOML value (a bare word is taken as a string)."""
    if "=" not in text:
        raise SceneError(f"--set {text!r}: expected section.key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key, value


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: not valid TOML: {exc}") from None


def load_scene(name_or_path: str, overrides=()) -> Scene:
    """Read, merge with the runner's defaults, apply ``section.key=value`` overrides and
    validate. Raises :class:`SceneError` naming the key and value of the first problem."""
    path = find_scene(name_or_path)
    data = _read_toml(path)
    for text in overrides:
        key, value = parse_override(text) if isinstance(text, str) else text
        parts = key.split(".")
        if len(parts) != 2:
            raise SceneError(f"--set {key}: expected section.key")
        data.setdefault(parts[0], {})
        if not isinstance(data[parts[0]], dict):
            raise SceneError(f"--set {key}: {parts[0]} is not a section")
        law = data.get("law", {})
        if key in ("law.name", "law.file") and isinstance(law, dict) and law.get(parts[1]) != value:
            # another law: the file's parameters belong to the old one; give the new ones
            # with further --set law.KEY=VALUE (or law.file)
            for k in [k for k in law if k not in LAW_META_KEYS]:
                law.pop(k)
            if key == "law.file":
                law.pop("name", None)
        data[parts[0]][parts[1]] = value
    return validate_scene(data, str(path))


def validate_scene(data: dict, source: str = "<dict>") -> Scene:
    data = copy.deepcopy(data)
    runners = runner_registry()
    runner_name = data.pop("scene", None)
    if runner_name not in runners:
        raise SceneError(f"scene = {runner_name!r}: expected one of {', '.join(runners)}")
    runner = runners[runner_name]
    description = data.pop("description", "")
    if not isinstance(description, str):
        raise SceneError(f"description = {description!r}: expected a string")
    schema = dict(COMMON_SCHEMA)
    schema["run"] = runner.RUN_SCHEMA
    defaults = runner.DEFAULTS
    sections = {}
    for name in data:
        if name not in schema:
            raise SceneError(f"unknown section [{name}] in {source}; sections: "
                             + ", ".join(schema))
        if not isinstance(data[name], dict):
            raise SceneError(f"{name} = {data[name]!r}: expected a [{name}] table")
    for name, spec in schema.items():
        given = data.get(name, {})
        merged = dict(defaults.get(name, {}))
        if name == "law" and ("name" in given or "file" in given):
            merged = {k: v for k, v in merged.items() if k in LAW_META_KEYS}
            if "file" in given:
                merged.pop("name", None)
        merged.update(given)
        out = {}
        for key, value in merged.items():
            if name == "law" and key not in LAW_META_KEYS:
                out[key] = value  # a law parameter: checked by the law's schema (_resolve_law)
                continue
            if key not in spec:
                raise SceneError(f"unknown key {name}.{key} = {value!r} in {source}; "
                                 f"[{name}] takes: " + ", ".join(spec))
            out[key] = spec[key].check(f"{name}.{key}", value)
        sections[name] = out
    scene = Scene(runner_name, description, sections, source)
    _resolve_law(scene, Path(source).parent if source != "<dict>" else Path("."))
    runner.check(scene)
    return scene


def _law_values(law_cls, params: dict) -> dict:
    """The scene's leniency on law values: a list parameter given as one number is a 1-list,
    a scalar one given as a 1-list is its number, and keys a law declares a default for may be
    left out."""
    params = dict(params)
    for p in law_cls.parameters:
        if p.name not in params:
            if p.default is not None:
                params[p.name] = copy.deepcopy(p.default)
            continue
        value = params[p.name]
        if p.vector and not isinstance(value, list):
            params[p.name] = [value]
        elif not p.vector and isinstance(value, list):
            if len(value) != 1:
                raise SceneError(f"law.{p.name} = {value!r}: the {law_cls.name} law takes one "
                                 f"number ({p.describe()})")
            params[p.name] = value[0]
    return params


def _resolve_law(scene: Scene, base: Path):
    law = scene["law"]
    params = {k: v for k, v in law.items() if k not in LAW_META_KEYS}
    name = law.get("name")
    if "file" in law:
        from .paramfile import read_params

        p = Path(law["file"])
        if not p.is_absolute() and not p.exists():
            p = base / p
        try:
            file_law, file_params = read_params(p)
        except (OSError, ValueError) as exc:
            raise SceneError(f"law.file = {law['file']!r}: {exc}") from None
        if name is not None and name != file_law:
            raise SceneError(f"law.name = {name!r} but law.file holds law {file_law!r}")
        name, params = file_law, file_params
    if name is None:
        raise SceneError("law.name: missing (or give law.file)")
    try:
        law_cls = law_class(name)
    except ValueError:
        raise SceneError(f"law.name = {name!r}: expected one of "
                         + ", ".join(map(repr, law_names()))) from None
    params = _law_values(law_cls, params)
    try:
        scene.law_params = law_cls.check_params(params)
    except ValueError as exc:
        raise SceneError(f"law: {exc}") from None
    for key in [k for k in law if k not in LAW_META_KEYS and k in scene.law_params]:
        law[key] = scene.law_params[key]  # the normalised value (a file's values win)
    scene.law_name = name
    law["name"] = name
