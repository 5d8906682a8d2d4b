"""Kelvin–Voigt bond law: a spring k [Pa] in parallel with a dashpot μ [Pa·s].

σ = k ε + μ ε̇: the damped elastic bond of DEM. It is not a generalized Maxwell body (the
dashpot alone would be an arm of infinite stiffness), so it defines its own closed forms:

- complex modulus G* = k + iωμ (G' = k, G'' = μω, dynamic viscosity μ' = μ at every ω);
- relaxation modulus G(t) = k + μ δ(t): :meth:`relaxation_modulus` returns the regular part k
  for t ≥ 0; the impulse μ δ(t) at t = 0 (a step strain needs an infinite force) is left out;
- creep compliance J(t) = (1 − e^{−kt/μ})/k (retardation time μ/k, no instantaneous part);
- η₀ = lim G''/ω = μ.

Update (per channel, explicit): the history holds the spring stress s_e = k e and the dashpot
stress s_d = μ ė, so that ``stress_of(h)`` = s_e + s_d is the stress of the last step. A step
with strain increment Δe does

    s_e' = s_e + k Δe,    s_d' = (μ/Δt) Δe,

the spring exactly, the dashpot at the step's mean rate Δe/Δt (exact for a constant rate; on a
sinusoid of ωΔt ≪ 1 the rate lags by Δt/2, an error of order ωΔt/2 in the phase). The update is
the same for both ``integrator`` names. Coefficients: ``[k, μ/Δt]``.

Stable Δt (velocity Verlet, one bond between masses m_i, m_j, y = kA/L, c = μA/L,
1/m* = 1/m_i + 1/m_j, ω² = y/m*, γ = c/m*): the dashpot force uses the backward difference
(u^{n} − u^{n−1})/Δt, so u^{n+1} − 2u^n + u^{n−1} = −Δt²ω² u^n − Δtγ (u^n − u^{n−1}), with
characteristic polynomial z² + (ω²Δt² + γΔt − 2) z + (1 − γΔt). Both roots lie in the unit disc
iff ω²Δt² + 2γΔt < 4, i.e.

    Δt < 2 / (√(ω² + γ²/4) + γ/2),

which is the spring-plus-dashpot rule of :mod:`tibpm.mechanics.stable_dt` with the terms (k, μ). The same
holds mode by mode for any network (the dashpot matrix is μ/k times the stiffness matrix).
"""

from __future__ import annotations

import numpy as np

from tibpm.laws.base import BondLaw, held
from tibpm.laws.params import Param, omega_array, time_array, plain


class KelvinVoigtLaw(BondLaw):
    """σ = k ε + μ ε̇; history per channel (k e, μ ė); coefficients [k, μ/Δt]."""

    name = "kelvin_voigt"
    parameters = (
        Param("k", "Pa", "spring modulus"),
        Param("mu", "Pa·s", "dashpot viscosity, in parallel with the spring"),
    )
    history_per_channel = 2

    def coefficients(self, dt):
        if not dt > 0.0:
            raise ValueError(f"dt = {plain(dt)!r}: the Kelvin–Voigt update needs a step > 0 s")
        return np.array([self.params["k"], self.params["mu"] / float(dt)])

    def stability_terms(self, dt):
        """(k, μ): the spring and the dashpot as velocity Verlet sees them, for every Δt."""
        return float(self.params["k"]), float(self.params["mu"])

    def advance(self, h, de, coef):
        spring = held(h[0] + coef[0] * de)
        dashpot = held(coef[1] * de)
        return [spring, dashpot], self.stress_of([spring, dashpot])

    def stress_of(self, h):
        return h[0] + h[1]

    def describe(self):
        p = self.params
        return (f"kelvin_voigt (explicit update: spring exact, dashpot at the step's mean rate): "
                f"k={p['k']}, mu={p['mu']}")

    # ------------------------------------------------------------------ closed forms
    def complex_modulus(self, omega):
        w = omega_array(omega)
        return np.asarray(self.params["k"] + 1j * w * self.params["mu"])

    def relaxation_modulus(self, t):
        """k for t ≥ 0: the regular part of G(t) = k + μ δ(t) (the impulse is left out)."""
        return np.full(time_array(t).shape, self.params["k"])

    def creep_compliance(self, t):
        tt = time_array(t)
        k, mu = self.params["k"], self.params["mu"]
        return -np.expm1(-tt * (k / mu)) / k

    def zero_shear_viscosity(self):
        return self.params["mu"]
