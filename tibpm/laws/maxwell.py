"""Generalized Maxwell bond law (N arms k_i, μ_i plus a spring k_e) and the elastic law.

The elastic law is the generalized Maxwell law with no arm and k_e = k: one channel update
serves both.
"""

from __future__ import annotations

import numpy as np

from tibpm.laws.base import BondLaw, held, arm_coefficients, split_arms_for_stability
from tibpm.laws.params import Param, plain


class MaxwellLaw(BondLaw):
    """σ = k_e ε + Σ σ_i,  σ̇_i/k_i + σ_i/μ_i = ε̇.

    History per channel: the N arm stresses, then the spring stress (when k_e > 0).
    Coefficients: ``[a_1..a_N, b_1..b_N, k_e]`` with each arm advanced as
    s_i' = a_i s_i + b_i Δe (see :func:`tibpm.laws.base.arm_coefficients` for the exponential
    and trapezoidal derivations) and the spring as s_e' = s_e + k_e Δe.
    """

    name = "maxwell"
    parameters = (
        Param("k", "Pa", "arm spring moduli k_i", vector=True, default=[]),
        Param("mu", "Pa·s", "arm dashpot viscosities mu_i, same length as k", vector=True,
              allow_inf=True, default=[]),
        Param("k_e", "Pa", "equilibrium (parallel) spring modulus", allow_zero=True,
              default=0.0),
    )

    def __init__(self, params, integrator="auto"):
        super().__init__(params, integrator)
        arms = self.as_maxwell_arms()
        self.k = np.asarray(arms["k"], dtype=float)
        self.mu = np.asarray(arms["mu"], dtype=float)
        self.k_e = float(arms["k_e"])
        self.n_arms = len(self.k)
        self.has_spring = self.k_e > 0.0 or self.n_arms == 0
        self.history_per_channel = self.n_arms + (1 if self.has_spring else 0)

    @classmethod
    def check_consistency(cls, params):
        if len(params["k"]) != len(params["mu"]):
            raise ValueError(f"maxwell parameters 'k' and 'mu' must have the same length, got "
                             f"len(k) = {len(params['k'])} ({plain(params['k'])!r}) and len(mu) = "
                             f"{len(params['mu'])} ({plain(params['mu'])!r})")
        return params

    def as_maxwell_arms(self):
        p = self.params
        return {"k": list(p["k"]), "mu": list(p["mu"]), "k_e": p["k_e"]}

    def coefficients(self, dt):
        a, b = arm_coefficients(self.k, self.mu, dt, self.integrator)
        return np.concatenate([a, b, [self.k_e]])

    def stability_terms(self, dt):
        spring, dashpot = split_arms_for_stability(self.k, self.mu, dt, self.integrator)
        return spring + self.k_e, dashpot

    def advance(self, h, de, coef):
        n = self.n_arms
        new = [held(coef[arm] * h[arm] + coef[n + arm] * de) for arm in range(n)]
        if self.has_spring:
            new.append(held(h[n] + coef[2 * n] * de))
        return new, self.stress_of(new)

    def stress_of(self, h):
        s = h[0]
        for value in h[1:]:
            s = s + value
        return s


class ElasticLaw(MaxwellLaw):
    """Linear elastic bond, σ = k ε: the generalized Maxwell law with no arm and k_e = k."""

    name = "elastic"
    parameters = (Param("k", "Pa", "spring modulus"),)

    @classmethod
    def check_consistency(cls, params):
        return params

    def as_maxwell_arms(self):
        return {"k": [], "mu": [], "k_e": self.params["k"]}
