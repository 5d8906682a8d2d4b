"""The contract every bond law follows (see :mod:`tibpm.laws`)."""

from __future__ import annotations

import numpy as np

INTEGRATORS = ("exponential", "trapezoidal")


class BondLaw:
    """A linear viscoelastic bond law.

    Subclasses set ``name`` and ``history_per_channel`` and implement :meth:`coefficients`,
    :meth:`stability_terms` and :meth:`make_channel_funcs`.
    """

    name = "?"
    history_per_channel = 1

    def __init__(self, params: dict, integrator: str = "auto"):
        from ..analysis.viscoelastic import check_params

        self.params = check_params(self.name, params)
        if integrator == "auto":
            integrator = self.default_integrator()
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator = {integrator!r}: expected 'auto' or one of "
                             f"{', '.join(INTEGRATORS)}")
        self.integrator = integrator

    def default_integrator(self) -> str:
        """The exponential (L-stable) update: stable and non-ringing on every arm, however
        short its relaxation time against Δt; the trapezoidal one only on request."""
        return "exponential"

    def coefficients(self, dt: float) -> np.ndarray:
        """Per-step coefficients (1-D float array) for step ``dt`` (s)."""
        raise NotImplementedError

    def stability_terms(self, dt: float) -> tuple[float, float]:
        """(spring modulus in Pa, dashpot viscosity in Pa·s) that the explicit integrator sees
        at step ``dt``: what sets the stable time step."""
        raise NotImplementedError

    def make_channel_funcs(self, hist, coef):
        """Taichi functions ``update(b, off, stride, de) -> s`` (advance one channel of bond b,
        whose history scalar h sits at ``hist[b, off + h*stride]``, by the strain increment
        ``de``, returning the new generalised stress) and ``stress(b, off, stride) -> s``."""
        raise NotImplementedError

    def describe(self) -> str:
        pars = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"{self.name} ({self.integrator} update): {pars}"


def arm_coefficients(k, mu, dt, integrator):
    """Per-arm update s' = a s + b Δe of Maxwell arms (spring k [Pa] in series with dashpot
    μ [Pa·s]); arrays (n,) in, (a, b) arrays out.

    Exponential (exact for a constant strain rate over the step): with z = Δt/τ, τ = μ/k,
        a = e^{−z},  b = k (1 − e^{−z}) / z  (→ k as z → 0, → μ/Δt as z → ∞: a dashpot).
    Trapezoidal (Crank–Nicolson on ṡ/k + s/μ = ė):
        a = (1/k − Δt/2μ) / (1/k + Δt/2μ),  b = 1 / (1/k + Δt/2μ)
    (a → −1 as z → ∞: A-stable but not L-stable, the arm rings).
    Both are written with 1/k and 1/μ so that μ = ∞ (a spring) and k → ∞ (a dashpot) are exact
    limits without NaN.
    """
    k = np.asarray(k, dtype=float)
    mu = np.asarray(mu, dtype=float)
    inv_mu = np.where(np.isinf(mu), 0.0, 1.0 / np.where(np.isinf(mu), 1.0, mu))
    if integrator == "exponential":
        z = dt * k * inv_mu
        a = np.exp(-z)
        small = z < 1e-8
        zs = np.where(small, 1.0, z)
        b = np.where(small, k * (1.0 - 0.5 * z), k * (-np.expm1(-z)) / zs)
        return a, b
    if integrator == "trapezoidal":
        h = 0.5 * dt * inv_mu
        inv_k = 1.0 / k
        return (inv_k - h) / (inv_k + h), 1.0 / (inv_k + h)
    raise ValueError(f"integrator = {integrator!r}: expected one of {', '.join(INTEGRATORS)}")


def split_arms_for_stability(k, mu, dt, integrator):
    """(spring modulus, dashpot viscosity) of Maxwell arms as an explicit step sees them.

    Trapezoidal: every arm's glassy stiffness k_i counts as a spring, whatever τ_i is.
    Exponential: an arm with τ_i < Δt answers within the step like a dashpot μ_i; the others
    count as springs k_i.
    """
    k = np.asarray(k, dtype=float)
    mu = np.asarray(mu, dtype=float)
    if integrator == "trapezoidal" or len(k) == 0:
        return float(k.sum()), 0.0
    tau = mu / k
    fast = tau < dt
    return float(k[~fast].sum()), float(mu[fast].sum())
