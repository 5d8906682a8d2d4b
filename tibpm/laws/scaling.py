"""Material law → bond law: every stiffness [Pa] and viscosity [Pa·s] divided by a factor.

A bonded sample's moduli are its bond law's times a micro–macro factor β (dimensionless,
G*_sample = β G*_law), so the bond law that reproduces a material law is that law / β.
"""

from __future__ import annotations

import math

from tibpm.laws.registry import check_params
from tibpm.laws.params import plain


def scale_params(law: str, params: dict, factor: float) -> dict:
    """The parameters of the registered law ``law`` with every k [Pa] and μ [Pa·s] divided by
    ``factor`` (β, finite and > 0); list parameters element by element, validated both ways
    (ValueError otherwise)."""
    if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
        raise ValueError(f"beta must be a finite number > 0, got {plain(factor)!r}")
    p = check_params(law, params)
    out = {}
    for key, v in p.items():
        out[key] = [x / factor for x in v] if isinstance(v, list) else v / factor
    return check_params(law, out)


def shift_params(law: str, params: dict, a_t: float, b_t: float = 1.0) -> dict:
    """The parameters of ``law`` at another temperature by time–temperature superposition,
    G*_T(ω) = b_T G*_ref(a_T ω): every stiffness [Pa] times b_T and every viscosity [Pa·s]
    times a_T b_T (so every relaxation time τ_i = μ_i/k_i times a_T). A spring–dashpot law's G*
    is homogeneous of degree one in (k, iωμ), so the rule holds for every registered law;
    a law with a parameter of another unit is refused (ValueError), as are a_T, b_T not
    finite and > 0."""
    from tibpm.laws.registry import law_class

    for name, value in (("a_T", a_t), ("b_T", b_t)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {plain(value)!r}")
    p = check_params(law, params)
    factors = {}
    for spec in law_class(law).parameters:
        if spec.unit == "Pa":
            factors[spec.name] = b_t
        elif spec.unit == "Pa·s":
            factors[spec.name] = a_t * b_t
        else:
            raise ValueError(f"law {law!r}: parameter {spec.name} [{spec.unit}] is neither a "
                             "stiffness [Pa] nor a viscosity [Pa·s]: no temperature shift rule")
    out = {key: ([x * factors[key] for x in v] if isinstance(v, list) else v * factors[key])
           if key in factors else v for key, v in p.items()}
    return check_params(law, out)
