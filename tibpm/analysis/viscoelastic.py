"""Closed-form linear viscoelastic laws of the tibpm bonds (no Taichi).

Every function takes SI units and numpy arrays: stiffnesses ``k`` in Pa, viscosities ``mu`` in
Pa·s, angular frequencies ``omega`` in rad/s, times ``t`` in s.  Array arguments may have any
shape; results have the same shape as the ``omega`` / ``t`` argument (a 0-d input gives a 0-d
array).

Laws (``LAW_PARAMETERS`` holds the same in words):

``elastic``
    ``{"k": float}``: a spring, G* = k.
``burgers``
    ``{"k_m", "mu_m", "k_k", "mu_k"}``: a Maxwell element (k_m, mu_m) in series with a Kelvin
    element (k_k parallel to mu_k).  J* = 1/k_m + 1/(i ω mu_m) + 1/(k_k + i ω mu_k), G* = 1/J*.
``maxwell``
    ``{"k": [..], "mu": [..], "k_e": float}``: N Maxwell arms (k_i, mu_i, tau_i = mu_i/k_i) in
    parallel with a spring k_e >= 0.  G' = k_e + Σ k_i (ωτ_i)²/(1+(ωτ_i)²),
    G'' = Σ k_i ωτ_i/(1+(ωτ_i)²).

``mu = inf`` is allowed everywhere (the dashpot locks: an arm becomes a spring) and gives
finite, NaN-free results.  See ``/work/shared/physics.md`` for the sources.
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Mapping

import numpy as np

__all__ = [
    "LAW_PARAMETERS",
    "LAWS",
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

LAW_PARAMETERS: dict[str, dict[str, str]] = {
    "elastic": {
        "k": "spring modulus [Pa], > 0",
    },
    "burgers": {
        "k_m": "Maxwell-element spring modulus [Pa], > 0",
        "mu_m": "Maxwell-element dashpot viscosity [Pa·s], > 0 (inf allowed: no flow)",
        "k_k": "Kelvin-element spring modulus [Pa], > 0",
        "mu_k": "Kelvin-element dashpot viscosity [Pa·s], > 0 (inf allowed: Kelvin element rigid)",
    },
    "maxwell": {
        "k": "list of arm spring moduli k_i [Pa], each > 0 (any length, 0 allowed)",
        "mu": "list of arm dashpot viscosities mu_i [Pa·s], each > 0 (inf allowed), same length as k",
        "k_e": "equilibrium (parallel) spring modulus [Pa], >= 0",
    },
}
LAWS = tuple(LAW_PARAMETERS)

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


# --------------------------------------------------------------------------- validation

def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _scalar(law: str, key: str, value: Any, *, allow_inf: bool, allow_zero: bool) -> float:
    if not _is_number(value):
        raise ValueError(
            f"{law} parameter {key!r} must be a number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise ValueError(f"{law} parameter {key!r} must be finite"
                         f"{' or +inf' if allow_inf else ''}, got {value!r}")
    if v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{law} parameter {key!r} must be {'>= 0' if allow_zero else '> 0'}, "
                         f"got {value!r}")
    return v


def _vector(law: str, key: str, value: Any, *, allow_inf: bool) -> list[float]:
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise ValueError(f"{law} parameter {key!r} must be a 1-d list, got shape {value.shape}")
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"{law} parameter {key!r} must be a list of numbers, got {value!r} "
                         f"({type(value).__name__})")
    out = []
    for i, v in enumerate(value):
        out.append(_scalar(law, f"{key}[{i}]", v, allow_inf=allow_inf, allow_zero=False))
    return out


def check_params(law: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Validate the parameters of a law and return a normalised copy.

    Parameters
    ----------
    law : {"elastic", "burgers", "maxwell"}
    params : mapping
        See ``LAW_PARAMETERS``.  Stiffnesses in Pa, viscosities in Pa·s.

    Returns
    -------
    dict
        A new dict: scalars as ``float``, ``maxwell`` ``k``/``mu`` as lists of ``float``.

    Raises
    ------
    ValueError
        Naming the bad key and value: unknown law, unknown or missing key, wrong type, a
        non-positive k or mu (``k_e`` may be 0), lists of unequal length, NaN or infinite values
        (``mu`` may be ``inf``: a locked dashpot).
    """
    if not isinstance(law, str) or law not in LAW_PARAMETERS:
        raise ValueError(f"unknown law {law!r}; known laws: {', '.join(LAWS)}")
    if not isinstance(params, Mapping):
        raise ValueError(f"{law} parameters must be a mapping, got {type(params).__name__}")
    expected = LAW_PARAMETERS[law]
    for key in params:
        if key not in expected:
            raise ValueError(f"unknown {law} parameter {key!r} (= {params[key]!r}); "
                             f"expected keys: {', '.join(expected)}")
    for key in expected:
        if key not in params:
            raise ValueError(f"missing {law} parameter {key!r}; expected keys: {', '.join(expected)}")
    out: dict[str, Any] = {}
    if law == "elastic":
        out["k"] = _scalar(law, "k", params["k"], allow_inf=False, allow_zero=False)
    elif law == "burgers":
        for key in ("k_m", "mu_m", "k_k", "mu_k"):
            out[key] = _scalar(law, key, params[key], allow_inf=key.startswith("mu"),
                               allow_zero=False)
    else:
        out["k"] = _vector(law, "k", params["k"], allow_inf=False)
        out["mu"] = _vector(law, "mu", params["mu"], allow_inf=True)
        if len(out["k"]) != len(out["mu"]):
            raise ValueError(f"maxwell parameters 'k' and 'mu' must have the same length, got "
                             f"len(k) = {len(out['k'])} ({params['k']!r}) and len(mu) = "
                             f"{len(out['mu'])} ({params['mu']!r})")
        out["k_e"] = _scalar(law, "k_e", params["k_e"], allow_inf=False, allow_zero=True)
    return out


def n_parameters(law: str, params: Mapping[str, Any] | None = None, *, arms: int | None = None) -> int:
    """Number of free parameters of a law (maxwell: 2 N + 1, N from ``params`` or ``arms``)."""
    if law == "elastic":
        return 1
    if law == "burgers":
        return 4
    if law == "maxwell":
        n = len(params["k"]) if params is not None else int(arms)
        return 2 * n + 1
    raise ValueError(f"unknown law {law!r}; known laws: {', '.join(LAWS)}")


# --------------------------------------------------------------------------- helpers

def _omega_array(omega: Any) -> np.ndarray:
    w = np.asarray(omega, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("omega must be finite and >= 0 [rad/s]")
    return w


def _time_array(t: Any) -> np.ndarray:
    tt = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(tt)) or np.any(tt < 0):
        raise ValueError("t must be finite and >= 0 [s]")
    return tt


def relaxation_times(params: Mapping[str, Any]) -> np.ndarray:
    """Relaxation times tau_i = mu_i / k_i [s] of maxwell parameters, shape (N,) (inf allowed)."""
    p = check_params("maxwell", params)
    return np.asarray(p["mu"], dtype=float) / np.asarray(p["k"], dtype=float)


def _maxwell_parts(p: Mapping[str, Any], w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G', G'' of validated maxwell params at angular frequencies w (NaN-free for tau = inf)."""
    gp = np.full(w.shape, p["k_e"], dtype=float)
    gpp = np.zeros(w.shape, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k, mu in zip(p["k"], p["mu"]):
            if math.isinf(mu):  # a locked dashpot: the arm is a spring at every omega
                x = np.full(w.shape, np.inf)
            else:
                x = w * (mu / k)  # omega tau
            inv = 1.0 / x
            # k x^2/(1+x^2) = k/(1 + 1/x^2);  k x/(1+x^2) = k/(x + 1/x): exact limits at 0 and inf
            gp = gp + k / (1.0 + inv * inv)
            gpp = gpp + k / (x + inv)
    return gp, gpp


def _burgers_parts(p: Mapping[str, Any], w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G', G'' of validated burgers params, via J' and J'' (NaN-free for mu = inf, w = 0)."""
    k_m, mu_m, k_k, mu_k = p["k_m"], p["mu_m"], p["k_k"], p["mu_k"]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Kelvin element: 1/(k_k + i w mu_k) = [1/(1+y^2) - i/(y + 1/y)] / k_k,  y = w mu_k / k_k
        if math.isinf(mu_k):  # rigid Kelvin element at every omega
            y = np.full(w.shape, np.inf)
        else:
            y = w * (mu_k / k_k)
        inv_y = 1.0 / y
        j1 = 1.0 / k_m + 1.0 / (k_k * (1.0 + y * y))
        j2 = 1.0 / (k_k * (y + inv_y))
        if not math.isinf(mu_m):
            j2 = j2 + 1.0 / (w * mu_m)  # inf at w = 0
        # G* = 1/(J' - i J''): G' = 1/(J' + J''^2/J'), G'' = 1/(J'' + J'^2/J'')
        gp = 1.0 / (j1 + j2 * j2 / j1)
        gpp = 1.0 / (j2 + j1 * j1 / j2)
    return gp, gpp


# --------------------------------------------------------------------------- moduli

def complex_modulus(law: str, params: Mapping[str, Any], omega: Any) -> np.ndarray:
    """Complex modulus G*(ω) = G' + i G'' [Pa], same shape as ``omega`` [rad/s, >= 0].

    This is the single implementation of the laws' frequency response; ``moduli`` and
    ``dynamic_viscosity`` use it.
    """
    p = check_params(law, params)
    w = _omega_array(omega)
    if law == "elastic":
        gp, gpp = np.full(w.shape, p["k"]), np.zeros(w.shape)
    elif law == "burgers":
        gp, gpp = _burgers_parts(p, w)
    else:
        gp, gpp = _maxwell_parts(p, w)
    return gp + 1j * gpp


def moduli(law: str, params: Mapping[str, Any], omega: Any) -> tuple[np.ndarray, np.ndarray]:
    """Storage and loss moduli (G'(ω), G''(ω)) [Pa], each with the shape of ``omega`` [rad/s]."""
    g = complex_modulus(law, params, omega)
    return g.real.copy(), g.imag.copy()


def dynamic_viscosity(law: str, params: Mapping[str, Any], omega: Any) -> np.ndarray:
    """Dynamic viscosity μ'(ω) = G''(ω)/ω [Pa·s], shape of ``omega`` [rad/s].

    For maxwell this is Σ μ_i/(1+(ωτ_i)²).  At ω = 0 the limit ``zero_shear_viscosity`` is
    returned.
    """
    w = _omega_array(omega)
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
    elastic: 0.  For a solid (k_e > 0, or burgers with μ_m = inf) this is the low-frequency limit
    of μ', not a steady-shear viscosity, which is infinite.
    """
    p = check_params(law, params)
    if law == "elastic":
        return 0.0
    if law == "burgers":
        if not math.isinf(p["mu_m"]):
            return p["mu_m"]
        p = burgers_to_maxwell(p)
    return float(sum(mu for mu in p["mu"] if not math.isinf(mu)))


# --------------------------------------------------------------------------- time domain

def burgers_to_maxwell(params: Mapping[str, Any]) -> dict[str, Any]:
    """The generalized Maxwell parameters equivalent to a Burgers body (exact).

    With finite μ_m, μ_k: two arms and k_e = 0.  1/τ₁, 1/τ₂ are the roots of
    μ_m μ_k x² − (μ_m k_k + μ_k k_m + μ_m k_m) x + k_m k_k = 0, and the arm moduli G₁, G₂ solve
    G₁ + G₂ = k_m, G₁τ₁ + G₂τ₂ = μ_m.  Arms are returned with τ₁ > τ₂.

    Limits: μ_k = inf gives one arm (k_m, μ_m); μ_m = inf gives the Zener solid
    k_e = k_m k_k/(k_m + k_k), one arm k_m²/(k_m + k_k) with τ = μ_k/(k_m + k_k); both inf give
    no arm and k_e = k_m.
    """
    p = check_params("burgers", params)
    k_m, mu_m, k_k, mu_k = p["k_m"], p["mu_m"], p["k_k"], p["mu_k"]
    if math.isinf(mu_k) and math.isinf(mu_m):
        return {"k": [], "mu": [], "k_e": k_m}
    if math.isinf(mu_k):
        return {"k": [k_m], "mu": [mu_m], "k_e": 0.0}
    if math.isinf(mu_m):
        k_e = k_m * k_k / (k_m + k_k)
        k1 = k_m * k_m / (k_m + k_k)
        return {"k": [k1], "mu": [k1 * mu_k / (k_m + k_k)], "k_e": k_e}
    # rates x = 1/tau: a x^2 - b x + c = 0, in terms of the element rates to avoid overflow
    # divide by mu_m mu_k:  x^2 - (k_k/mu_k + k_m/mu_k + k_m/mu_m) x + (k_m/mu_m)(k_k/mu_k) = 0
    r_m, r_k = k_m / mu_m, k_k / mu_k
    s = r_k + k_m / mu_k + r_m
    prod = r_m * r_k
    # s^2 - 4 prod written as a sum of positive terms (no cancellation)
    disc = (r_k + k_m / mu_k - r_m) ** 2 + 4.0 * r_m * k_m / mu_k
    x_fast = 0.5 * (s + math.sqrt(disc))
    x_slow = prod / x_fast
    tau1, tau2 = 1.0 / x_slow, 1.0 / x_fast
    # G1 (tau1 - tau2) = mu_m - k_m tau2
    g1 = (mu_m - k_m * tau2) / (tau1 - tau2)
    g2 = k_m - g1
    return {"k": [g1, g2], "mu": [g1 * tau1, g2 * tau2], "k_e": 0.0}


def maxwell_to_burgers(params: Mapping[str, Any]) -> dict[str, float]:
    """Inverse of ``burgers_to_maxwell`` for two arms with k_e = 0 (raises ValueError otherwise).

    k_m = G₁ + G₂, μ_m = G₁τ₁ + G₂τ₂; with S = 1/τ₁ + 1/τ₂ and P = 1/(τ₁τ₂):
    μ_k = μ_m k_m / (S μ_m − P μ_m²/k_m − k_m), k_k = P μ_m μ_k / k_m.
    """
    p = check_params("maxwell", params)
    if len(p["k"]) != 2 or p["k_e"] != 0.0:
        raise ValueError("maxwell_to_burgers needs exactly 2 arms and k_e = 0, got "
                         f"{len(p['k'])} arms and k_e = {p['k_e']!r}")
    (g1, g2), (m1, m2) = p["k"], p["mu"]
    if any(math.isinf(m) for m in (m1, m2)):
        raise ValueError("maxwell_to_burgers needs finite mu, got mu = "
                         f"{[m1, m2]!r}")
    x1, x2 = g1 / m1, g2 / m2
    k_m = g1 + g2
    mu_m = m1 + m2
    # denominator = S mu_m - P mu_m^2/k_m - k_m = g1 g2 (x1 - x2)^2 / (k_m x1 x2) >= 0
    den = g1 * g2 * (x1 - x2) ** 2 / (k_m * x1 * x2)
    if not den > 0:
        raise ValueError("two Maxwell arms with equal relaxation times are a single Maxwell "
                         "element: no finite Burgers equivalent")
    mu_k = mu_m * k_m / den
    k_k = x1 * x2 * mu_m * mu_k / k_m
    return {"k_m": k_m, "mu_m": mu_m, "k_k": k_k, "mu_k": mu_k}


def relaxation_modulus(law: str, params: Mapping[str, Any], t: Any) -> np.ndarray:
    """Relaxation modulus G(t) [Pa] at times ``t`` [s, >= 0], shape of ``t``.

    maxwell: k_e + Σ k_i exp(−t/τ_i); burgers: via ``burgers_to_maxwell`` (exact);
    elastic: k.
    """
    p = check_params(law, params)
    tt = _time_array(t)
    if law == "elastic":
        return np.full(tt.shape, p["k"])
    if law == "burgers":
        p = burgers_to_maxwell(p)
    g = np.full(tt.shape, p["k_e"], dtype=float)
    for k, mu in zip(p["k"], p["mu"]):
        g = g + k * np.exp(-tt * (k / mu))
    return g


def _maxwell_retardation(p: Mapping[str, Any]) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Retardation spectrum of validated maxwell params.

    Returns (J_g, 1/η₀ or 0, c_j, λ_j) with J(t) = J_g + t/η₀ + Σ c_j (1 − e^{−t/λ_j}).
    The retardation rates are the zeros of Q(s) = k_e + Σ k_i sτ_i/(1 + sτ_i) on the negative
    axis; they interlace with the relaxation rates, so each is bracketed and found by brentq.
    """
    from scipy.optimize import brentq

    k_e = p["k_e"]
    rates: dict[float, float] = {}
    for k, mu in zip(p["k"], p["mu"]):
        if math.isinf(mu):
            k_e += k  # a locked arm is a spring
        else:
            a = k / mu
            rates[a] = rates.get(a, 0.0) + k  # merge arms with equal tau
    a = np.array(sorted(rates))
    kk = np.array([rates[x] for x in a])
    g_glassy = k_e + float(kk.sum())
    if g_glassy <= 0:
        raise ValueError("maxwell law with no arm and k_e = 0 has no finite creep compliance")
    inv_eta = 0.0 if k_e > 0 else 1.0 / float(np.sum(kk / a))

    def q(x: float) -> float:  # Q(-x) = k_e - Σ k_i x/(a_i - x)
        return k_e - float(np.sum(kk * x / (a - x)))

    brackets = [(a[j], a[j + 1]) for j in range(len(a) - 1)]
    if k_e > 0 and len(a):
        brackets.append((0.0, a[0]))
    zeros = []
    for lo, hi in brackets:
        # Q(-x) decreases from +inf (x -> lo+, lo a pole) to -inf (x -> hi-); at lo = 0, Q = k_e > 0
        eps = 1e-13
        lo_b = lo * (1 + eps) if lo > 0 else 0.0
        hi_b = hi * (1 - eps)
        zeros.append(brentq(q, lo_b, hi_b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500))
    x = np.array(zeros, dtype=float)
    if x.size:
        dq = np.array([float(np.sum(kk * a / (a - xj) ** 2)) for xj in x])
        c = 1.0 / (x * dq)
        lam = 1.0 / x
    else:
        c = lam = np.zeros(0)
    return 1.0 / g_glassy, inv_eta, c, lam


def creep_compliance(law: str, params: Mapping[str, Any], t: Any) -> np.ndarray:
    """Creep compliance J(t) [1/Pa] at times ``t`` [s, >= 0], shape of ``t``.

    burgers: J = 1/k_m + t/μ_m + (1 − e^{−k_k t/μ_k})/k_k (closed form); elastic: 1/k;
    maxwell: exact, from the retardation spectrum J = 1/G_g + t/η₀ (only when k_e = 0)
    + Σ c_j (1 − e^{−t/λ_j}), with G_g = k_e + Σ k_i and the retardation rates 1/λ_j the
    zeros of k_e + Σ k_i sτ_i/(1+sτ_i) (found by bracketed root search, one per gap between
    relaxation rates).
    """
    p = check_params(law, params)
    tt = _time_array(t)
    if law == "elastic":
        return np.full(tt.shape, 1.0 / p["k"])
    if law == "burgers":
        k_m, mu_m, k_k, mu_k = p["k_m"], p["mu_m"], p["k_k"], p["mu_k"]
        return 1.0 / k_m + tt / mu_m - np.expm1(-tt * (k_k / mu_k)) / k_k
    jg, inv_eta, c, lam = _maxwell_retardation(p)
    out = np.full(tt.shape, jg) + tt * inv_eta
    for cj, lj in zip(c, lam):
        out = out - cj * np.expm1(-tt / lj)
    return out
