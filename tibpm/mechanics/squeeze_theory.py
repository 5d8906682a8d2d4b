"""Exact references of lubricated squeeze flow (frictionless plates, free lateral surface) at
constant plate speed: a homogeneous biaxial extension of a sample of volume V between plates a
gap h(t) = h₀ − v t apart, ε̇_z = ḣ/h = −v/h, ε̇_r = v/(2h).

Material: a generalized Maxwell law given as material moduli, arms (k_i Pa, μ_i Pa·s) and an
equilibrium spring k_e (Pa). Forces are compressive positive (N), stresses Pa, times s.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def gap(h0: float, speed: float, t) -> np.ndarray:
    """h(t) = h₀ − v t (m), t (s) any shape."""
    return h0 - speed * np.asarray(t, float)


def newtonian_force(viscosity: float, speed: float, volume: float, h) -> np.ndarray:
    """F = 3η|ḣ|V/h² (N) of an incompressible Newtonian fluid of viscosity η (Pa·s) and
    volume V (m³) at gap h (m, any shape), plate speed |ḣ| (m/s)."""
    return 3.0 * viscosity * abs(speed) * volume / np.asarray(h, float) ** 2


def linear_stress(k, mu, k_e: float, h0: float, speed: float, t, poisson: float = 0.5):
    """σ(t) = ∫_0^t E(t − s) ε̇ ds (Pa, shape of t) of the small-strain linear prediction, the
    engineering strain ε = v t/h₀ from rest, E(t) = 2(1 + ν) G(t), G(t) = k_e + Σ k_i e^{−t/λ_i},
    λ_i = μ_i/k_i; closed form: 2(1 + ν) (v/h₀) (k_e t + Σ μ_i (1 − e^{−t/λ_i}))."""
    k, mu = np.asarray(k, float), np.asarray(mu, float)
    t = np.asarray(t, float)[..., None]
    lam = mu / k
    integral = k_e * t[..., 0] + np.sum(mu * -np.expm1(-t / lam), axis=-1)
    return 2.0 * (1.0 + poisson) * speed / h0 * integral


def linear_stress_elastic_bulk(k, mu, k_e: float, bulk: float, h0: float, speed: float, t,
                               bond_bulk: float = 2.0 / 3.0, rtol: float = 1e-10):
    """σ(t) (Pa, shape (len(t),), t increasing from 0) of the small-strain squeeze, ε = v t/h₀,
    of an isotropic solid whose shear relaxes as G(t) = k_e + Σ k_i e^{−t/λ_i} and whose bulk
    modulus is the elastic ``bulk`` K (Pa, a volume term) plus ``bond_bulk`` × G(t) (the
    network's own: 2/3 for the cubic lattice with α = 1, ν = 0): uniaxial stress, the lateral
    strain solved from σ_rr = 0 (Radau). K → ∞ gives :func:`linear_stress` at ν = ½."""
    k, mu = np.asarray(k, float), np.asarray(mu, float)
    lam, t = mu / k, np.asarray(t, float)
    if t.ndim != 1 or np.any(np.diff(t) < 0) or t[0] < 0:
        raise ValueError("t: a 1-D increasing array from ≥ 0 (s)")
    n, rate, b = len(k), speed / h0, float(bond_bulk)
    # each arm's stress per unit modulus along z and r: the strain measures 2(ε − tr/3) + b tr
    cz, cr = (4.0 / 3.0 + b, -4.0 / 3.0 + 2.0 * b), (-2.0 / 3.0 + b, 2.0 / 3.0 + 2.0 * b)

    def rhs(_, y):
        sr = y[n:2 * n]
        # σ_rr = Σ sr + k_e (cr · ε) + K tr ε = 0, differentiated, solved for ε̇_r
        stiff = (np.sum(k) + k_e) * cr[1] + 2.0 * bulk
        er = (np.sum(sr / lam) - ((np.sum(k) + k_e) * cr[0] + bulk) * rate) / stiff
        return np.concatenate([k * (cz[0] * rate + cz[1] * er) - y[:n] / lam,
                               k * (cr[0] * rate + cr[1] * er) - sr / lam, [rate, er]])

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.zeros(2 * n + 2), method="Radau", t_eval=t,
                    rtol=rtol, atol=1e-12)
    if not sol.success:
        raise RuntimeError(f"elastic-bulk integration failed: {sol.message}")
    ez, er = sol.y[2 * n], sol.y[2 * n + 1]
    return (np.sum(sol.y[:n], axis=0) + k_e * (cz[0] * ez + cz[1] * er)
            + bulk * (ez + 2.0 * er))


def lodge_stress(k, mu, k_e: float, h0: float, speed: float, t, rtol: float = 1e-10):
    """The compressive plate stress (Pa, shape (len(t),), t increasing from 0) of the
    multi-mode Lodge / upper-convected Maxwell fluid from rest: per arm (G_i = k_i,
    λ_i = μ_i/k_i) τ̇_rr = 2ε̇_r τ_rr − τ_rr/λ_i + 2G_i ε̇_r, τ̇_zz = 2ε̇_z τ_zz − τ_zz/λ_i
    + 2G_i ε̇_z, with the neo-Hookean equilibrium spring k_e (h₀/h − h²/h₀²) beside them; with
    σ_rr = 0 the plate stress is Σ(τ_rr − τ_zz) + that (Radau)."""
    k, mu = np.asarray(k, float), np.asarray(mu, float)
    lam = mu / k
    t = np.asarray(t, float)
    if t.ndim != 1 or np.any(np.diff(t) < 0) or t[0] < 0:
        raise ValueError("t: a 1-D increasing array from ≥ 0 (s)")
    n = len(k)

    def rhs(time, y):
        h = h0 - speed * time
        ez, er = -speed / h, 0.5 * speed / h
        rr, zz = y[:n], y[n:]
        return np.concatenate([2 * er * rr - rr / lam + 2 * k * er,
                               2 * ez * zz - zz / lam + 2 * k * ez])

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.zeros(2 * n), method="Radau", t_eval=t,
                    rtol=rtol, atol=1e-9)
    if not sol.success:
        raise RuntimeError(f"Lodge integration failed: {sol.message}")
    h = h0 - speed * t
    arms = np.sum(sol.y[:n] - sol.y[n:], axis=0)
    return arms + k_e * (h0 / h - h ** 2 / h0 ** 2)


def plate_force(stress, volume: float, h) -> np.ndarray:
    """F = σ V/h (N): the plate stress σ (Pa) over the sample's cross-section V/h (m²)."""
    return np.asarray(stress, float) * volume / np.asarray(h, float)


def plate_stress(force, volume: float, h) -> np.ndarray:
    """σ = F h/V (Pa): the plate force F (N) over the present cross-section V/h (m²) of an
    incompressible sample of volume V (m³) at gap h (m); the inverse of :func:`plate_force`."""
    return np.asarray(force, float) * np.asarray(h, float) / float(volume)


def apparent_viscosity(force, speed: float, volume: float, h) -> np.ndarray:
    """F h²/(3|ḣ|V) (Pa·s): the Newtonian-equivalent viscosity of a squeeze force F (N)."""
    return np.asarray(force, float) * np.asarray(h, float) ** 2 / (3.0 * abs(speed) * volume)


def shelled_footprint_radius(centres, shell: float) -> float:
    """√(A/π) (m): the radius of the disc of the area A of the centres' (N, 3) m convex
    footprint in the x–y plane dilated by ``shell`` (m): A = A_hull + P r + π r² (2-D Steiner)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(np.asarray(centres, float)[:, :2])
    r = float(shell)
    return float(np.sqrt((hull.volume + hull.area * r + np.pi * r ** 2) / np.pi))
