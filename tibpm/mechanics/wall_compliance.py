"""A viscoelastic sample compressed through compliant walls: the plate's travel shared between
the sample's strain and the walls' Hertz overlaps, quasi-statically.

A plate moving at v (m/s) squeezes a sample of height h (m) between ``n_walls`` walls (the plate
and the bottom), each indented by the Hertz overlap of one column's force,
δ = c σ^(2/3) (m, c from the contact, σ the plate stress in Pa). With the sample's uniaxial
relaxation modulus M(t) = factor × G_law(t) (Prony arms), the plate travel is

    v t = ε(t) h + n c σ(t)^(2/3),    σ(t) = ∫ M(t − s) dε(s),

a Volterra equation for ε, stepped here with each arm's exact exponential update for a strain
linear within a step, and at each step the one unknown solved in y = σ^(1/3), where the
travel equation is a cubic increasing in y ≥ 0 (Newton from above converges monotonically).
The walls matter most at the start: δ ∝ σ^(2/3) is steep at small loads, so while the load
builds up the walls take a large share of the travel and the stress lags the rigid-wall
prediction.
"""

from __future__ import annotations

import numpy as np

from tibpm.mechanics.linear_prediction import prony

__all__ = ["hertz_column_coefficient", "walled_ramp_stress"]


def hertz_column_coefficient(e_star: float, radius: float) -> float:
    """c (m Pa^(-2/3)) of one wall's overlap δ = c σ^(2/3) under a plate stress σ (Pa) carried
    by columns of spheres of ``radius`` (m), one column per (2r)² of the wall: the Hertz
    overlap (3F/(4E*√r))^(2/3) of F = σ (2r)² against a plane, E* (Pa) the contact's
    effective modulus."""
    if not (e_star > 0 and radius > 0):
        raise ValueError(f"e_star = {e_star!r} Pa, radius = {radius!r} m: expected both > 0")
    return (3.0 * (2.0 * radius) ** 2 / (4.0 * e_star * np.sqrt(radius))) ** (2.0 / 3.0)


def walled_ramp_stress(law, factor: float, plate_speed: float, height: float, n_walls: int,
                       c_wall: float, times, substeps: int = 4,
                       first_substeps: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """(σ (n,) Pa, ε (n,)): the plate stress and the sample's strain at ``times`` (s, (n,),
    increasing, > 0) of the ramp v t from rest (``plate_speed`` v m/s) through ``n_walls``
    walls of overlap c σ^(2/3) each (``c_wall``, :func:`hertz_column_coefficient`), the sample
    of ``height`` (m) and modulus ``factor`` × G_law(t). ``substeps`` steps between two times,
    ``first_substeps`` from 0 to the first (where the walls' share changes fastest: at 100
    the first sample's stress is within 0.01 % of the converged one on a glassy law). c = 0:
    rigid walls, ε = v t/h (exact: 1e-13)."""
    t_out = np.asarray(times, float)
    if t_out.ndim != 1 or not np.all(np.diff(t_out) > 0) or not t_out[0] > 0:
        raise ValueError(f"times = {t_out!r}: expected positive increasing times (s)")
    k_e, k, tau = prony(law)
    locked = ~np.isfinite(tau)
    k_e, k, tau = factor * (k_e + float(np.sum(k[locked]))), factor * k[~locked], tau[~locked]
    arms = np.zeros(len(k))          # the arms' stresses (Pa)
    eps, y = 0.0, 0.0                # strain, σ^(1/3)
    n_c = n_walls * c_wall
    sigma_out, eps_out = np.empty(len(t_out)), np.empty(len(t_out))
    t_prev = 0.0
    for j, t_next in enumerate(t_out):
        n_sub = first_substeps if j == 0 else substeps
        for t in np.linspace(t_prev, t_next, n_sub + 1)[1:]:
            h = t - t_prev
            a = np.exp(-h / tau)
            b = k * tau * -np.expm1(-h / tau) / h        # each arm's stress per unit Δε
            base = k_e * eps + float(np.sum(arms * a))   # σ at Δε = 0
            slope = k_e + float(np.sum(b))               # dσ/dΔε
            # travel: (ε + (y³ − base)/slope) h + n c y² = v t, a cubic increasing in y ≥ 0
            p3, p2 = height / slope, n_c
            p0 = (eps - base / slope) * height - plate_speed * t
            if p0 >= 0.0:                                # the plate clear of the sample
                y = 0.0
            else:
                y = max(y, np.cbrt(-p0 / p3))            # above the root: Newton descends
                for _ in range(60):
                    f = p3 * y ** 3 + p2 * y ** 2 + p0
                    step = f / (3.0 * p3 * y ** 2 + 2.0 * p2 * y)
                    y -= step
                    if abs(step) <= 1e-13 * y:
                        break
            d_eps = (y ** 3 - base) / slope
            arms = arms * a + b * d_eps
            eps += d_eps
            t_prev = t
        sigma_out[j], eps_out[j] = y ** 3, eps
    return sigma_out, eps_out
