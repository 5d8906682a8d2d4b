"""Material law → bond law: every stiffness [Pa] and viscosity [Pa·s] divided by a factor.

A bonded sample's moduli are its bond law's times a micro–macro factor β (dimensionless,
G*_sample = β G*_law), so the bond law that reproduces a material law is that law / β.
"""

from __future__ import annotations

import math

from tibpm.laws.registry import check_params


def scale_params(law: str, params: dict, factor: float) -> dict:
    """The parameters of the registered law ``law`` with every k [Pa] and μ [Pa·s] divided by
    ``factor`` (β, finite and > 0); list parameters element by element, validated both ways
    (ValueError otherwise)."""
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise ValueError(f"beta must be a finite number > 0, got {factor!r}")
    p = check_params(law, params)
    out = {}
    for key, v in p.items():
        out[key] = [x / factor for x in v] if isinstance(v, list) else v / factor
    return check_params(law, out)
