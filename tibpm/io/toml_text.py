"""The one TOML writer of tibpm (scene files, scene text in records, law parameter files).

:func:`dumps` writes top-level keys first, then one ``[table]`` per nested mapping; floats with
``repr`` (exact round trip; ``inf``, ``-inf``, ``nan`` as TOML spells them), strings with every
control character escaped (a newline becomes ``\\n``), numpy scalars and arrays as plain
numbers and lists, keys whose value is None left out (TOML has no null). The text is parsed
back with ``tomllib`` before it is returned, so what is written can always be read.
"""

from __future__ import annotations

import math
import re
import tomllib
from typing import Any, Mapping

import numpy as np

__all__ = ["TomlWriteError", "dumps", "toml_value"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


class TomlWriteError(ValueError):
    """A value that TOML cannot hold; the message names the key."""


def _string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(key: Any) -> str:
    key = str(key)
    return key if _BARE_KEY.match(key) else _string(key)


def _float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))  # shortest repr that round-trips; always has '.', 'e', or both


def toml_value(v: Any, where: str = "value") -> str:
    """One TOML value (inline: lists and mappings on one line). where: the key, for errors."""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return _float(float(v))
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x, where) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {toml_value(x, f'{where}.{k}')}"
                               for k, x in v.items() if x is not None) + "}"
    if v is None:
        raise TomlWriteError(f"{where}: None cannot be written to TOML")
    raise TomlWriteError(f"{where}: cannot write a {type(v).__name__} ({v!r}) to TOML")


def dumps(doc: Mapping[str, Any], comment: str | None = None) -> str:
    """TOML text of ``doc``: top-level values, then a ``[name]`` table for each mapping value.

    comment: optional first line(s), written as ``# ...`` comments.
    """
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    tables = []
    for key, value in doc.items():
        if value is None:
            continue
        if isinstance(value, Mapping):
            tables.append((key, value))
        else:
            lines.append(f"{_key(key)} = {toml_value(value, str(key))}")
    for name, table in tables:
        lines.append(f"\n[{_key(name)}]" if lines else f"[{_key(name)}]")
        for key, value in table.items():
            if value is not None:
                lines.append(f"{_key(key)} = {toml_value(value, f'{name}.{key}')}")
    text = "\n".join(lines) + "\n"
    try:
        tomllib.loads(text)  # never hand out text that cannot be read back
    except tomllib.TOMLDecodeError as exc:  # pragma: no cover - a bug in this writer
        raise TomlWriteError(f"the TOML writer produced unreadable text: {exc}") from None
    return text
