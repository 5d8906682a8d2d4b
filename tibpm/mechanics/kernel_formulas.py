"""Formulas of the kernel-stress term (:mod:`tibpm.engine.terms.kernel_stress`): one arm's
upper-convected Maxwell update, and the term's stable time step.

Arm update over Δt (s) at the velocity gradient L (3, 3) 1/s, shear modulus G (Pa) and
relaxation time λ (s; 0 stands for ∞, an elastic arm): the convected part first,
τ* = τ + Δt (L τ + τ Lᵀ), then the relaxation and the source over the step exactly at a
constant D′ (the deviatoric part of D = (L + Lᵀ)/2):

    τ′ = τ* e^(−Δt/λ) + 2 G λ (1 − e^(−Δt/λ)) D′,

which stays bounded at Δt ≫ λ (the arm's viscous stress 2 G λ D′) and is τ* + 2 G Δt D′ for
the elastic arm.
"""

from __future__ import annotations

import numpy as np

#: below this Δt/λ the factor λ(1 − e^(−Δt/λ)) is taken from its series
SMALL_RATIO = 1e-6


def arm_update(tau, grad, shear_modulus: float, relaxation_time: float, dt: float):
    """τ′ (3, 3) Pa of the rule above (numpy): τ (3, 3) Pa, grad L (3, 3) 1/s, G Pa, λ s
    (0: elastic), Δt s."""
    tau, grad = np.asarray(tau, float), np.asarray(grad, float)
    d = 0.5 * (grad + grad.T)
    d_dev = d - np.trace(d) / 3.0 * np.eye(3)
    convected = tau + dt * (grad @ tau + tau @ grad.T)
    decay, weight = _relaxation(relaxation_time, dt, np.exp)
    return convected * decay + 2.0 * shear_modulus * weight * d_dev


def _relaxation(lam, dt, exp):
    """(e^(−Δt/λ), λ(1 − e^(−Δt/λ))), (1, Δt) for λ = 0 (elastic)."""
    if lam <= 0.0:
        return 1.0, dt
    c = dt / lam
    if c < SMALL_RATIO:
        return 1.0 - c, dt * (1.0 - 0.5 * c)
    e = exp(-c)
    return e, lam * (1.0 - e)


def taichi_arm_update():
    """The same rule as a Taichi function ``update(tau, L, G, λ, dt) -> τ′`` (3×3 matrices)."""
    import taichi as ti

    @ti.func
    def update(tau, grad, g, lam, dt):
        d = 0.5 * (grad + grad.transpose())
        d_dev = d - (d[0, 0] + d[1, 1] + d[2, 2]) / 3.0 * ti.Matrix.identity(ti.f64, 3)
        convected = tau + dt * (grad @ tau + tau @ grad.transpose())
        decay, weight = 1.0, dt
        if lam > 0.0:
            c = dt / lam
            if c < SMALL_RATIO:
                decay, weight = 1.0 - c, dt * (1.0 - 0.5 * c)
            else:
                e = ti.exp(-c)
                decay, weight = e, lam * (1.0 - e)
        return convected * decay + 2.0 * g * weight * d_dev

    return update


def full_moment(support: float) -> float:
    """A₀ = (2π/21) R³ (m³): the neighbour moment Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij of a full
    neighbourhood, A₀ I, for the term's unnormalised Wendland C2 gradient ∇_i W = −20 (1 − q)³
    (x_i − x_j)/R² (q = r/R): ∫₀^R 20 (1 − r/R)³/R² r²/3 4π r² dr; R the support (m)."""
    return 2.0 * np.pi / 21.0 * support ** 3


def stable_dt(bulk_modulus: float, shear_moduli, relaxation_times, density,
              reference_volume, core_stiffness: float = 0.0) -> float:
    """Δt (s) in which the longitudinal wave crosses the smallest particle spacing Δx (the cube
    root of the smallest reference volume, m³): the root of Δt² M(Δt) = ρ Δx², M = K + 4/3
    Σ_a G_a min(1, λ_a/Δt), so that an arm faster than the step counts as its dashpot
    (Δt ≤ 3ρΔx²/(4η_a), the explicit viscous limit) and a slow one as its spring; density (N,)
    kg/m³ the particles' mass over their reference volume; λ_a = inf or 0: elastic; with a
    repulsive core of stiffness κ K Δx (core_stiffness κ > 0) also at most √(ρ Δx²/(2 κ K)),
    √(m/(2k)) for the pair spring k (equal to the K-alone root at κ = 1/2). Before any safety
    factor."""
    g = np.asarray(shear_moduli, float)
    lam = np.where(np.asarray(relaxation_times, float) <= 0, np.inf, relaxation_times)
    rho_dx2 = float(np.min(density)) * float(np.min(reference_volume)) ** (2.0 / 3.0)

    def excess(dt):
        return dt * dt * (bulk_modulus + 4.0 / 3.0 * np.sum(g * np.minimum(1.0, lam / dt))
                          ) - rho_dx2

    hi = np.sqrt(rho_dx2 / bulk_modulus)      # K alone: the largest root
    lo = np.sqrt(rho_dx2 / (bulk_modulus + 4.0 / 3.0 * g.sum()))
    for _ in range(200):                       # excess rises with Δt: bisection
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess(mid) < 0 else (lo, mid)
    if core_stiffness > 0:
        lo = min(lo, np.sqrt(rho_dx2 / (2.0 * core_stiffness * bulk_modulus)))
    return lo
