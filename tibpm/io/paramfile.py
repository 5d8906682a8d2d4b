"""Law parameter files (TOML), no Taichi.

A parameter file holds one bond law and its parameters, in SI units (Pa, Pa·s)::

    # written by tibpm calibrate ...
    law = "maxwell"
    [params]
    k = [3067.0, 13890.0, 3980000.0, 4065.6]
    mu = [3711.0, 108.7, 63.1, 373.4]
    k_e = 7422.8
    [meta]
    rmsd_pct = 0.05

``read_params`` validates with the law registry (``tibpm.laws.check_params``); ``write_params``
writes floats with ``repr`` so that ``read_params(write_params(p)) == p`` exactly.
"""

from __future__ import annotations

import os
import tomllib
from typing import Any, Mapping

from tibpm.laws.registry import check_params
from tibpm.io.toml_text import TomlWriteError, dumps

__all__ = ["ParamFileError", "read_params", "read_param_file", "write_params"]

_TOP_KEYS = ("law", "params", "meta")


class ParamFileError(ValueError):
    """A parameter file that cannot be read or does not hold a valid law."""


def read_param_file(path: str | os.PathLike) -> tuple[str, dict[str, Any], dict[str, Any]]:
    """Read a parameter file: ``(law, params, meta)`` (``meta`` is {} when absent).

    Raises ``ParamFileError`` (a ``ValueError``) naming the file and the bad key.
    """
    path = os.fspath(path)
    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise ParamFileError(f"{path}: cannot read parameter file: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamFileError(f"{path}: not valid TOML: {exc}") from None
    for key in doc:
        if key not in _TOP_KEYS:
            raise ParamFileError(f"{path}: unknown top-level key {key!r}; "
                                 f"expected {', '.join(_TOP_KEYS)}")
    if "law" not in doc:
        raise ParamFileError(f"{path}: missing key 'law'")
    if "params" not in doc:
        raise ParamFileError(f"{path}: missing table [params]")
    law, params, meta = doc["law"], doc["params"], doc.get("meta", {})
    if not isinstance(params, dict):
        raise ParamFileError(f"{path}: 'params' must be a table, got {params!r}")
    if not isinstance(meta, dict):
        raise ParamFileError(f"{path}: 'meta' must be a table, got {meta!r}")
    try:
        params = check_params(law, params)
    except ValueError as exc:
        raise ParamFileError(f"{path}: {exc}") from None
    return law, params, meta


def read_params(path: str | os.PathLike) -> tuple[str, dict[str, Any]]:
    """Read a parameter file and return ``(law, params)``, validated and normalised."""
    law, params, _ = read_param_file(path)
    return law, params


# --------------------------------------------------------------------------- writing


def write_params(path: str | os.PathLike, law: str, params: Mapping[str, Any],
                 meta: Mapping[str, Any] | None = None, *, comment: str | None = None) -> None:
    """Write a law and its parameters to a TOML parameter file.

    Parameters
    ----------
    path : file to write (overwritten).
    law, params : validated with ``check_params`` first; floats written exactly (repr).
    meta : optional table of extra information (numbers, strings, booleans, lists, tables;
        keys whose value is None are left out).
    comment : optional first line(s), written as TOML comments (default
        "written by tibpm").
    """
    path = os.fspath(path)
    try:
        p = check_params(law, params)
    except ValueError as exc:
        raise ParamFileError(f"{path}: {exc}") from None
    try:
        text = dumps({"law": law, "params": p, "meta": dict(meta) if meta else None},
                     comment=comment or "written by tibpm")
    except TomlWriteError as exc:
        raise ParamFileError(f"{path}: {exc}") from None
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
