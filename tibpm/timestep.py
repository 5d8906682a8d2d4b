"""Stable time-step estimate of velocity Verlet on a bonded sample.

For each bond and channel the two-body eigenfrequency is ω² = y·(inverse mass), with
y = g·k_spring (g the channel's geometry factor, k_spring the spring modulus the law presents
to an explicit step) and the inverse mass of the channel:
normal 1/m_i + 1/m_j; tangential 1/m_i + 1/m_j + a_i²/I_i + a_j²/I_j (a the lever arms to the
contact point); bending and twisting 1/I_i + 1/I_j. A dashpot c = g·μ_dash gives the rate
γ = c·(inverse mass). Per particle the bonds add up (Gershgorin's bound on the largest
eigenvalue): Ω_p² = Σ_b max_channel ω², Γ_p = Σ_b max_channel γ. Velocity Verlet with a
viscous term is stable for Δt < 2/(√(Ω² + Γ²/4) + Γ/2) (→ 2/Ω without damping, → 2/Γ for a
pure dashpot). For two particles and one bond this is exact.

The law's stiffness that an explicit step sees can depend on Δt (with the exponential update
an arm whose τ is far below Δt acts as a dashpot): see the laws' ``stability_terms``.
"""

from __future__ import annotations

import numpy as np

from .laws.base import BondLaw
from .system import BondedSystem


def _critical_for_terms(system: BondedSystem, spring: float, dashpot: float, alpha: float,
                        tangential: bool, moments: bool, prescribed: np.ndarray) -> float:
    i, j = system.bond_i, system.bond_j
    L, rb = system.rest_length, system.bond_radius
    free = ~prescribed
    inv_m = np.where(free, 1.0 / system.mass, 0.0)
    inv_i = np.where(free, 1.0 / system.inertia, 0.0)
    area = np.pi * rb ** 2
    inertia_b = 0.25 * np.pi * rb ** 4
    channels = [(area / L, inv_m[i] + inv_m[j])]
    if tangential:
        r = system.radius
        a_i = L * r[i] / (r[i] + r[j])
        a_j = L - a_i
        channels.append((alpha * area / L,
                         inv_m[i] + inv_m[j] + a_i ** 2 * inv_i[i] + a_j ** 2 * inv_i[j]))
    if moments:
        channels.append((inertia_b / L, inv_i[i] + inv_i[j]))
        channels.append((alpha * 2 * inertia_b / L, inv_i[i] + inv_i[j]))
    omega2 = np.max([g * spring * inv for g, inv in channels], axis=0)
    rate = np.max([g * dashpot * inv for g, inv in channels], axis=0)
    n = system.n_particles
    om2_p = np.bincount(i, omega2, n) + np.bincount(j, omega2, n)
    rate_p = np.bincount(i, rate, n) + np.bincount(j, rate, n)
    denom = np.sqrt(om2_p + 0.25 * rate_p ** 2) + 0.5 * rate_p
    denom = denom[free & (denom > 0)]
    if denom.size == 0:
        return float("inf")
    return float(2.0 / denom.max())


def critical_time_step(system: BondedSystem, law: BondLaw, *, alpha: float = 1.0,
                       tangential: bool = True, moments: bool = False,
                       prescribed_groups=()) -> float:
    """The largest stable Δt (s) of velocity Verlet for this sample and law, before any
    safety factor. Particles of ``prescribed_groups`` move kinematically (infinite mass).

    The law's stiffness as an explicit step sees it depends on Δt (an arm with τ ≪ Δt acts as
    a dashpot), so Δt is the root of Δt/Δt_crit(terms(Δt)) = 1, found by bisection in log Δt
    (the ratio grows with Δt).
    """
    prescribed = np.isin(system.group, list(prescribed_groups))
    args = (alpha, tangential, moments, prescribed)

    def ratio(dt):
        return dt / _critical_for_terms(system, *law.stability_terms(dt), *args)

    lo = _critical_for_terms(system, *law.stability_terms(0.0), *args)  # glassy: a lower bound
    if not np.isfinite(lo):
        return lo
    if ratio(lo) >= 1.0:
        return lo
    hi = 2.0 * lo
    while ratio(hi) < 1.0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12 * lo:
            return float("inf")
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        if ratio(mid) < 1.0:
            lo = mid
        else:
            hi = mid
        if hi / lo - 1.0 < 1e-12:
            break
    return float(lo)
