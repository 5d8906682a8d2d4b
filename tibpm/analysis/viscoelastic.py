"""Closed-form linear viscoelastic laws of the tibpm bonds (no Taichi): a façade over the
law registry :mod:`tibpm.laws`.

Every function takes a registered law name and its parameters in SI units and numpy arrays:
stiffnesses ``k`` in Pa, viscosities ``mu`` in Pa·s, angular frequencies ``omega`` in rad/s,
times ``t`` in s.  Array arguments may have any shape; results have the same shape as the
``omega`` / ``t`` argument (a 0-d input gives a 0-d array).  The formulas live with the laws
(:mod:`tibpm.laws.arms` for generalized Maxwell bodies, :mod:`tibpm.laws.burgers`,
:mod:`tibpm.laws.kelvin_voigt`); ``LAW_PARAMETERS`` describes every registered law's keys.

``mu = inf`` is allowed where a law's schema says so (the dashpot locks: an arm becomes a
spring) and gives finite, NaN-free results.
"""

from __future__ import annotations

from collections.abc import Mapping as _MappingABC
from typing import Any, Iterator, Mapping

import numpy as np

from tibpm.laws.burgers import burgers_to_maxwell, maxwell_to_burgers
from tibpm.laws.params import omega_array
from tibpm.laws.registry import LAWS as _REGISTRY
from tibpm.laws.registry import check_params, law_class, make_law

__all__ = [
    "LAW_PARAMETERS",
    "MATERIAL_1",
    "BURGERS_SETS",
    "check_params",
    "n_parameters",
    "complex_modulus",
    "moduli",
    "relaxation_modulus",
    "creep_compliance",
    "dynamic_viscosity",
    "zero_shear_viscosity",
    "burgers_to_maxwell",
    "maxwell_to_burgers",
    "relaxation_times",
]


class _LawParameters(_MappingABC):
    """Law name -> {key: description} for every registered law (a live view of the registry)."""

    def __getitem__(self, law: str) -> dict[str, str]:
        if law not in _REGISTRY:
            raise KeyError(law)
        return {p.name: p.describe() for p in _REGISTRY[law].parameters}

    def __iter__(self) -> Iterator[str]:
        return iter(list(_REGISTRY))

    def __len__(self) -> int:
        return len(_REGISTRY)


LAW_PARAMETERS: Mapping[str, dict[str, str]] = _LawParameters()

#: Material 1 of the seed (generalized Maxwell, 4 arms), in Pa and Pa·s.
MATERIAL_1: dict[str, Any] = {
    "k": [3067.0, 1.389e4, 3.98e6, 4065.6],
    "mu": [3711.0, 108.7, 63.1, 373.4],
    "k_e": 7422.8,
}

#: The seed's Burgers parameters fitted to sub-ranges of material 1's data
#: (``omega_min``/``omega_max`` in rad/s, ``params`` a burgers parameter dict).
BURGERS_SETS: list[dict[str, Any]] = [
    {"omega_min": 0.6, "omega_max": 1.9,
     "params": {"mu_m": 1.325e5, "mu_k": 1.55e4, "k_m": 1.36e4, "k_k": 3.24e4}},
    {"omega_min": 2.7, "omega_max": 8.1,
     "params": {"mu_m": 3.76e4, "mu_k": 0.31e4, "k_m": 1.8e4, "k_k": 2.62e4}},
    {"omega_min": 11.5, "omega_max": 34.1,
     "params": {"mu_m": 0.85e4, "mu_k": 658.1, "k_m": 3.22e4, "k_k": 2.14e4}},
    {"omega_min": 48.8, "omega_max": 146.5,
     "params": {"mu_m": 0.16e4, "mu_k": 220.2, "k_m": 7.33e4, "k_k": 2.56e4}},
    {"omega_min": 209.3, "omega_max": 632.4,
     "params": {"mu_m": 3.75e2, "mu_k": 77.86, "k_m": 5.03e5, "k_k": 3.98e4}},
]



def n_parameters(law: str, params: Mapping[str, Any] | None = None, *, arms: int | None = None) -> int:
    """Number of free parameters of a law (a list parameter counts its length, from ``params``
    or ``arms``: maxwell 2 N + 1)."""
    cls = law_class(law)
    if params is None:
        params = {p.name: [0.0] * int(arms) if p.vector else 0.0 for p in cls.parameters}
    return cls.n_parameters(params)


def relaxation_times(params: Mapping[str, Any]) -> np.ndarray:
    """Relaxation times tau_i = mu_i / k_i [s] of maxwell parameters, shape (N,) (inf allowed)."""
    p = check_params("maxwell", params)
    return np.asarray(p["mu"], dtype=float) / np.asarray(p["k"], dtype=float)


def complex_modulus(law: str, params: Mapping[str, Any], omega: Any) -> np.ndarray:
    """Complex modulus G*(ω) = G' + i G'' [Pa], same shape as ``omega`` [rad/s, >= 0]."""
    return make_law(law, params).complex_modulus(omega)


def moduli(law: str, params: Mapping[str, Any], omega: Any) -> tuple[np.ndarray, np.ndarray]:
    """Storage and loss moduli (G'(ω), G''(ω)) [Pa], each with the shape of ``omega`` [rad/s]."""
    g = complex_modulus(law, params, omega)
    return g.real.copy(), g.imag.copy()


def dynamic_viscosity(law: str, params: Mapping[str, Any], omega: Any) -> np.ndarray:
    """Dynamic viscosity μ'(ω) = G''(ω)/ω [Pa·s], shape of ``omega`` [rad/s].

    For maxwell this is Σ μ_i/(1+(ωτ_i)²).  At ω = 0 the limit ``zero_shear_viscosity`` is
    returned.
    """
    w = omega_array(omega)
    gpp = complex_modulus(law, params, w).imag
    with np.errstate(divide="ignore", invalid="ignore"):
        out = gpp / w
    if np.any(w == 0):
        out = np.where(w == 0, zero_shear_viscosity(law, params), out)
    return out


def zero_shear_viscosity(law: str, params: Mapping[str, Any]) -> float:
    """η₀ = lim_{ω→0} μ'(ω) [Pa·s].

    maxwell: Σ μ_i over the arms (an arm with μ_i = inf is a spring and adds nothing);
    burgers: μ_m (if μ_m = inf: the low-frequency limit of the remaining Zener solid);
    kelvin_voigt: μ; elastic: 0.  For a solid this is the low-frequency limit of μ', not a
    steady-shear viscosity, which is infinite.
    """
    return float(make_law(law, params).zero_shear_viscosity())


def relaxation_modulus(law: str, params: Mapping[str, Any], t: Any) -> np.ndarray:
    """Relaxation modulus G(t) [Pa] at times ``t`` [s, >= 0], shape of ``t``.

    maxwell: k_e + Σ k_i exp(−t/τ_i); burgers: via ``burgers_to_maxwell`` (exact);
    elastic: k; kelvin_voigt: k (the impulse μ δ(t) at t = 0 left out).
    """
    return make_law(law, params).relaxation_modulus(t)


def creep_compliance(law: str, params: Mapping[str, Any], t: Any) -> np.ndarray:
    """Creep compliance J(t) [1/Pa] at times ``t`` [s, >= 0], shape of ``t``.

    burgers: J = 1/k_m + t/μ_m + (1 − e^{−k_k t/μ_k})/k_k (closed form); elastic: 1/k;
    kelvin_voigt: (1 − e^{−kt/μ})/k; maxwell: exact, from the retardation spectrum
    (:func:`tibpm.laws.arms.arms_creep`).
    """
    return make_law(law, params).creep_compliance(t)
