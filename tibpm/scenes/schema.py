"""What a scene is, with no scene runner imported: the value spec of one key, the error, and the
validated :class:`Scene`. The loader (:mod:`tibpm.scenes.loader`) imports the runners; the runners
(:mod:`tibpm.scenes`) import only this module, so the imports run one way."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from tibpm.io.toml_text import dumps

SCENE_DIR = Path(__file__).parent
#: the keys of [volumetric_law] that are not its law's parameters
VOLUMETRIC_LAW_META_KEYS = ("name", "integrator")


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


@dataclass
class Scene:
    """A validated scene: runner name, sections as plain dicts, and where it came from.

    name: the scene's own name, which names its record (the stem of the scene file that was
    run; the runner's name when the scene has no file). warnings: doubts found while
    validating (``tibpm scene describe`` and ``run`` print them).
    """

    runner: str
    description: str
    sections: dict
    source: str
    law_name: str = ""
    law_params: dict = field(default_factory=dict)
    name: str = ""
    warnings: list = field(default_factory=list)

    def __post_init__(self):
        if not self.name:
            stem = Path(self.source).stem if self.source.endswith(".toml") else ""
            self.name = stem or self.runner

    def __getitem__(self, section):
        return self.sections[section]

    def to_toml(self) -> str:
        """The full parsed scene as TOML text (for records and ``scene describe``); ``tomllib``
        reads it back to the same scene."""
        sections = dict(self.sections)
        law = sections.get("law", {})
        if "file" in law and self.law_name:  # the file's parameters written out: self-contained
            sections["law"] = {**{k: v for k, v in law.items() if k != "file"},
                               "name": self.law_name, **self.law_params}
        return dumps({"scene": self.runner, "description": self.description, **sections})
