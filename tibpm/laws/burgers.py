"""Burgers bond law: a Maxwell element (k_m, μ_m) in series with a Kelvin element (k_k ∥ μ_k)."""

from __future__ import annotations

import numpy as np
import taichi as ti

from .base import BondLaw, split_arms_for_stability


def _inv(x):
    x = float(x)
    return 0.0 if np.isinf(x) else 1.0 / x


def burgers_coefficients(k_m, mu_m, k_k, mu_k, dt, integrator):
    """Coefficients (P00, P01, P10, P11, g0, g1) of the Burgers update in the state
    x = (s, u_k) (stress in Pa·m per unit geometry, Kelvin extension in m):

        s'   = P00 s + P01 u_k + g0 Δe
        u_k' = P10 s + P11 u_k + g1 Δe

    The two elements carry the same stress s; the strain splits as e = e_m + u_k with
        Maxwell: ė_m = ṡ/k_m + s/μ_m,      Kelvin: s = k_k u_k + μ_k u̇_k.

    Trapezoidal (Crank–Nicolson on both elements, the seed's update with f = −s). With
    A = 1 + k_kΔt/2μ_k, B = 1 − k_kΔt/2μ_k, q = Δt/2μ_k,
        C = q/A + 1/k_m + Δt/2μ_m,  D = q/A − 1/k_m + Δt/2μ_m:
    the Kelvin rule u_k' = (B u_k + q (s' + s))/A put into Δe = Δe_m + u_k' − u_k gives
        s' = (Δe + (1 − B/A) u_k − D s) / C.

    Exponential (L-stable; exact when the strain rate r = Δe/Δt is constant over the step).
    Eliminating u̇_k, the state obeys ẋ = M x + β r with
        M = [[−k_m(1/μ_m + 1/μ_k), k_m k_k/μ_k], [1/μ_k, −k_k/μ_k]],  β = (k_m, 0),
    so x' = e^{MΔt} x + (∫₀^Δt e^{Mτ} dτ) β Δe/Δt. Both parts come from one matrix
    exponential of the augmented matrix [[M, β], [0, 0]]·Δt. M's eigenvalues are −1/τ₁, −1/τ₂
    of the equivalent two Maxwell arms, so e^{MΔt} → 0 as Δt/τ → ∞ (no ringing).
    """
    imm, imk, ikm = _inv(mu_m), _inv(mu_k), _inv(k_m)
    if integrator == "trapezoidal":
        xk = 0.5 * k_k * dt * imk
        A, B, q = 1.0 + xk, 1.0 - xk, 0.5 * dt * imk
        C = q / A + ikm + 0.5 * dt * imm
        D = q / A - ikm + 0.5 * dt * imm
        p00, p01, g0 = -D / C, (2.0 * xk / A) / C, 1.0 / C
        p10 = (q / A) * (1.0 + p00)
        p11 = B / A + (q / A) * p01
        g1 = (q / A) * g0
        return np.array([p00, p01, p10, p11, g0, g1])
    if integrator == "exponential":
        from scipy.linalg import expm

        z = np.zeros((3, 3))
        z[0, 0] = -k_m * (imm + imk)
        z[0, 1] = k_m * k_k * imk
        z[1, 0] = imk
        z[1, 1] = -k_k * imk
        z[0, 2] = k_m
        e = expm(z * dt)
        return np.array([e[0, 0], e[0, 1], e[1, 0], e[1, 1], e[0, 2] / dt, e[1, 2] / dt])
    raise ValueError(f"integrator = {integrator!r}")


class BurgersLaw(BondLaw):
    """Burgers law; history per channel (s, u_k); coefficients of :func:`burgers_coefficients`."""

    name = "burgers"
    history_per_channel = 2

    def coefficients(self, dt):
        p = self.params
        return burgers_coefficients(p["k_m"], p["mu_m"], p["k_k"], p["mu_k"], dt,
                                    self.integrator)

    def stability_terms(self, dt):
        from ..analysis.viscoelastic import burgers_to_maxwell

        p = self.params
        if self.integrator == "trapezoidal" or np.isinf(p["mu_m"]) or np.isinf(p["mu_k"]):
            return float(p["k_m"]), 0.0
        arms = burgers_to_maxwell(self.params)
        return split_arms_for_stability(arms["k"], arms["mu"], dt, self.integrator)

    def make_channel_funcs(self, hist, coef):
        @ti.func
        def update(b, off, stride, de):
            s = hist[b, off]
            u = hist[b, off + stride]
            s_new = coef[0] * s + coef[1] * u + coef[4] * de
            hist[b, off + stride] = coef[2] * s + coef[3] * u + coef[5] * de
            hist[b, off] = s_new
            return s_new

        @ti.func
        def stress(b, off, stride):
            return hist[b, off]

        return update, stress
