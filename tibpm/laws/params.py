"""Parameter schema of a bond law and the checks of its inputs (no Taichi).

A law declares its material parameters as a tuple of :class:`Param`: name, SI unit, whether it
is one number or a list (one value per arm), and its bounds. :func:`check_schema` validates a
parameter mapping against that tuple and returns a normalised copy; every error names the law,
the key and the value.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np


@dataclass(frozen=True)
class Param:
    """One material parameter of a law.

    name: the key in scene files, parameter files and dicts. unit: "Pa" (a modulus) or "Pa·s"
    (a viscosity); calibration divides both by the micro-macro factor β and starts a fit from
    the data's |G*| (Pa) or |G*|/ω (Pa·s). doc: one line for ``scene describe`` and errors.
    vector: a list of numbers (one per arm, any length, 0 included) instead of one number.
    allow_zero: 0 is allowed (else the value must be > 0). allow_inf: +inf is allowed (a locked
    dashpot). default: the value a scene file may leave out (None: required).
    """

    name: str
    unit: str
    doc: str
    vector: bool = False
    allow_zero: bool = False
    allow_inf: bool = False
    default: Any = None

    def describe(self) -> str:
        """'doc [unit], > 0 (inf allowed)' in words."""
        bound = ">= 0" if self.allow_zero else "> 0"
        inf = " (inf allowed)" if self.allow_inf else ""
        kind = "list of " if self.vector else ""
        return f"{kind}{self.doc} [{self.unit}], {'each ' if self.vector else ''}{bound}{inf}"


def plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists (in a list, tuple
    or dict too), for messages: ``-0.00099``, not ``np.float64(-0.00099)``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return type(value)(plain(v) for v in value)
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    return value


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def check_scalar(law: str, key: str, value: Any, *, allow_inf: bool, allow_zero: bool) -> float:
    """``value`` as a float after the checks of a scalar parameter ``key`` of ``law``."""
    if not _is_number(value):
        raise ValueError(
            f"{law} parameter {key!r} must be a number, got {plain(value)!r} "
            f"({type(value).__name__})")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise ValueError(f"{law} parameter {key!r} must be finite"
                         f"{' or +inf' if allow_inf else ''}, got {plain(value)!r}")
    if v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{law} parameter {key!r} must be {'>= 0' if allow_zero else '> 0'}, "
                         f"got {plain(value)!r}")
    return v


def check_vector(law: str, key: str, value: Any, *, allow_inf: bool) -> list[float]:
    """``value`` as a list of floats, each > 0 (``allow_inf``: +inf too)."""
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ValueError(f"{law} parameter {key!r} must be a 1-d list, got shape {value.shape}")
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{law} parameter {key!r} must be a list of numbers, got {plain(value)!r} "
                         f"({type(value).__name__})")
    return [check_scalar(law, f"{key}[{i}]", v, allow_inf=allow_inf, allow_zero=False)
            for i, v in enumerate(value)]


def check_schema(law: str, schema: tuple[Param, ...], params: Mapping[str, Any]) -> dict:
    """Validate ``params`` against ``schema``: every key known, none missing, each value of its
    kind and within its bounds. Returns a new dict in schema order (floats, lists of floats)."""
    if not isinstance(params, Mapping):
        raise ValueError(f"{law} parameters must be a mapping, got {type(params).__name__}")
    names = [p.name for p in schema]
    for key in params:
        if key not in names:
            raise ValueError(f"unknown {law} parameter {key!r} (= {plain(params[key])!r}); "
                             f"expected keys: {', '.join(names)}")
    for key in names:
        if key not in params:
            raise ValueError(f"missing {law} parameter {key!r}; expected keys: {', '.join(names)}")
    out: dict[str, Any] = {}
    for p in schema:
        if p.vector:
            out[p.name] = check_vector(law, p.name, params[p.name], allow_inf=p.allow_inf)
        else:
            out[p.name] = check_scalar(law, p.name, params[p.name], allow_inf=p.allow_inf,
                                       allow_zero=p.allow_zero)
    return out


def omega_array(omega: Any) -> np.ndarray:
    """Angular frequencies as a float array (any shape), each finite and >= 0 rad/s."""
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("omega must be finite and >= 0 [rad/s]")
    return w


def time_array(t: Any) -> np.ndarray:
    """Times as a float array (any shape), each finite and >= 0 s."""
    tt = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(tt)) or np.any(tt < 0):
        raise ValueError("t must be finite and >= 0 [s]")
    return tt
