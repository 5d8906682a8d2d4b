"""Closed forms of a generalized Maxwell body (no Taichi): N arms (k_i [Pa], μ_i [Pa·s],
τ_i = μ_i/k_i) in parallel with a spring k_e [Pa].

Every law that can be written as Maxwell arms (elastic, maxwell, burgers) gets its moduli,
relaxation modulus and creep compliance from here through ``BondLaw.as_maxwell_arms``.
``arms`` is a validated dict ``{"k": [...], "mu": [...], "k_e": float}``; ``mu = inf`` (a locked
dashpot: the arm is a spring) gives finite, NaN-free results.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np


def arms_moduli(p: Mapping[str, Any], w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G', G'' [Pa] at angular frequencies w [rad/s]:
    G' = k_e + Σ k_i (ωτ_i)²/(1+(ωτ_i)²), G'' = Σ k_i ωτ_i/(1+(ωτ_i)²)."""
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


def arms_relaxation(p: Mapping[str, Any], tt: np.ndarray) -> np.ndarray:
    """G(t) = k_e + Σ k_i e^{−t/τ_i} [Pa] at times tt [s]."""
    g = np.full(tt.shape, p["k_e"], dtype=float)
    for k, mu in zip(p["k"], p["mu"]):
        g = g + k * np.exp(-tt * (k / mu))
    return g


def arms_zero_shear_viscosity(p: Mapping[str, Any]) -> float:
    """η₀ = Σ μ_i [Pa·s] over the arms (an arm with μ_i = inf is a spring and adds nothing)."""
    return float(sum(mu for mu in p["mu"] if not math.isinf(mu)))


def _retardation(p: Mapping[str, Any]) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Retardation spectrum: (J_g, 1/η₀ or 0, c_j, λ_j) with
    J(t) = J_g + t/η₀ + Σ c_j (1 − e^{−t/λ_j}).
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


def arms_creep(p: Mapping[str, Any], tt: np.ndarray) -> np.ndarray:
    """Creep compliance J(t) [1/Pa], exact from the retardation spectrum:
    J = 1/G_g + t/η₀ (only when k_e = 0) + Σ c_j (1 − e^{−t/λ_j}), G_g = k_e + Σ k_i."""
    jg, inv_eta, c, lam = _retardation(p)
    out = np.full(tt.shape, jg) + tt * inv_eta
    for cj, lj in zip(c, lam):
        out = out - cj * np.expm1(-tt / lj)
    return out
