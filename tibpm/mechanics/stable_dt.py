"""Stable time-step estimate of velocity Verlet on a bonded sample.

Verlet is stable while Δt < 2/ω_max. Every bond channel follows the same law, so the stiffness
the explicit step sees is the law's modulus K(Δt) (its ``stability_terms``: the flip-mode
modulus, which depends on Δt when an arm's τ is near or below Δt) times one geometric operator:
ω_max² = λ_max·K(Δt), λ_max the largest eigenvalue of M⁻¹K_unit for unit-modulus bonds, found
by power iteration on the linearised bond mechanics (:func:`unit_stiffness_eigenvalue`). For two
particles and one bond this is exact. A dashpot term Γ = λ_max·μ, if a law reports one, enters
as 2/(√(Ω² + Γ²/4) + Γ/2).
"""

from __future__ import annotations

import numpy as np

from tibpm.laws.base import BondLaw
from tibpm.mechanics.content_memo import ContentMemo, content_key
from tibpm.sample.periodic_image import bond_vectors
from tibpm.sample.system import BondedSystem


#: λ_max of :func:`unit_stiffness_eigenvalue` without ``extra``, by the content of the system and
#: the arguments: a scene asks for its sample's several times (its checks, each run's mass
#: scaling), and the answer is the same
_EIGENVALUES = ContentMemo()


def unit_stiffness_eigenvalue(system: BondedSystem, *, alpha: float = 1.0,
                              tangential: bool = True, moments: bool = False,
                              prescribed=None, iterations: int = 300, seed: int = 0,
                              spring: float = 1.0, extra=None) -> float:
    """λ_max of M⁻¹K for bonds of unit modulus (k = 1 Pa), in 1/(s²·Pa).

    K is the linearised bond stiffness at rest (normal g_n n nᵀ; tangential g_t on the
    contact-point displacement in the bond plane, coupling translation and rotation through the
    lever arms; bending g_b and twisting g_tw on the relative rotation), applied matrix-free;
    M holds the masses and moments of inertia; prescribed particles carry no degree of freedom.
    Power iteration with the Rayleigh quotient; a 2 % margin is added unless it converged.
    With ``extra`` (u (N, 3) m -> force (N, 3) N, a further linear restoring force such as the
    volumetric term's, :func:`tibpm.mechanics.bond_dilatation.linear_restoring`) and the law's ``spring``
    modulus (Pa): λ_max of M⁻¹(spring·K_unit + K_extra), in 1/s². Without ``extra`` the
    answer for the same system and arguments is kept and given again (no second iteration).
    """
    if extra is not None:
        return _power_iteration(system, alpha, tangential, moments, prescribed, iterations,
                                seed, spring, extra)
    key = content_key(system, alpha, tangential, moments,
                      np.zeros(0, bool) if prescribed is None else np.asarray(prescribed, bool),
                      iterations, seed, spring)
    return _EIGENVALUES.get(key, lambda: _power_iteration(
        system, alpha, tangential, moments, prescribed, iterations, seed, spring, None))


def _power_iteration(system: BondedSystem, alpha, tangential, moments, prescribed,
                     iterations, seed, spring, extra) -> float:
    """The power iteration of :func:`unit_stiffness_eigenvalue`."""
    i, j = system.bond_i, system.bond_j
    L, rb, r = system.rest_length, system.bond_radius, system.radius
    d = bond_vectors(system)
    nvec = d / np.linalg.norm(d, axis=1)[:, None]
    area = np.pi * rb ** 2
    inertia_b = 0.25 * np.pi * rb ** 4
    g_n, g_t = area / L, alpha * area / L
    g_b, g_tw = inertia_b / L, alpha * 2 * inertia_b / L
    a_i = L * r[i] / (r[i] + r[j])
    a_j = L - a_i
    n = system.n_particles
    free = np.ones(n, bool) if prescribed is None else ~prescribed
    rot = tangential or moments
    inv_m = np.where(free, 1.0 / system.mass, 0.0)[:, None]
    inv_i = np.where(free, 1.0 / system.inertia, 0.0)[:, None]

    def dot(a, b):
        return np.einsum("ij,ij->i", a, b)[:, None]

    def restoring(u, th):
        du = u[j] - u[i]
        fb = (g_n[:, None] * dot(du, nvec)) * nvec
        f = np.zeros_like(u)
        t = np.zeros_like(u)
        tb_i = np.zeros_like(du)
        tb_j = np.zeros_like(du)
        if tangential:
            delta = du - a_j[:, None] * np.cross(th[j], nvec) - a_i[:, None] * np.cross(th[i], nvec)
            ft = g_t[:, None] * (delta - dot(delta, nvec) * nvec)
            fb = fb + ft
            tb_i += a_i[:, None] * np.cross(nvec, ft)
            tb_j += a_j[:, None] * np.cross(nvec, ft)
        if moments:
            dth = th[j] - th[i]
            ax = dot(dth, nvec)
            mom = g_b[:, None] * (dth - ax * nvec) + (g_tw[:, None] * ax) * nvec
            tb_i += mom
            tb_j -= mom
        np.add.at(f, i, fb)
        np.add.at(f, j, -fb)
        if rot:
            np.add.at(t, i, tb_i)
            np.add.at(t, j, tb_j)
        return f, t

    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 3)) * np.sqrt(inv_m)
    th = rng.standard_normal((n, 3)) * np.sqrt(inv_i) if rot else np.zeros((n, 3))
    lam_old, lam = 0.0, 0.0
    for it in range(iterations):
        f, t = restoring(u, th)
        if extra is not None:
            f, t = spring * f + extra(u * free[:, None]) * free[:, None], spring * t
        energy = -(np.sum(f * u) + np.sum(t * th))          # zᵀ K z
        norm = np.sum(u * u / np.where(inv_m > 0, inv_m, np.inf)) + (
            np.sum(th * th / np.where(inv_i > 0, inv_i, np.inf)) if rot else 0.0)  # zᵀ M z
        if norm == 0.0:
            return 0.0
        lam = energy / norm
        u, th = -f * inv_m, -t * inv_i
        scale = np.sqrt(np.sum(u * u) + np.sum(th * th))
        if scale == 0.0:
            return 0.0
        u, th = u / scale, th / scale
        if it > 3 and abs(lam - lam_old) <= 1e-12 * abs(lam):
            return float(lam)
        lam_old = lam
    return float(lam * 1.02)


def _critical_for_terms(lam_unit: float, spring: float, dashpot: float,
                        extra_omega2: float = 0.0) -> float:
    """2/(√(Ω² + Γ²/4) + Γ/2) with Ω² = λ·spring + ``extra_omega2`` (1/s²), Γ = λ·dashpot (s)."""
    om2, rate = lam_unit * spring + extra_omega2, lam_unit * dashpot
    denom = np.sqrt(om2 + 0.25 * rate ** 2) + 0.5 * rate
    return float(2.0 / denom) if denom > 0 else float("inf")


def critical_time_step(system: BondedSystem, law: BondLaw, *, alpha: float = 1.0,
                       tangential: bool = True, moments: bool = False,
                       prescribed_groups=(), extra=None) -> float:
    """The largest stable Δt (s) of velocity Verlet for this sample and law, before any
    safety factor. Particles of ``prescribed_groups`` move kinematically (infinite mass).

    The law's stiffness as an explicit step sees it depends on Δt (an arm with τ ≪ Δt acts as
    a dashpot), so Δt is the root of Δt/Δt_crit(terms(Δt)) = 1, found by bisection in log Δt
    (the ratio grows with Δt). ``extra``: a further linear restoring force u -> f (the
    volumetric term, :func:`tibpm.mechanics.bond_dilatation.linear_restoring`), whose stiffness joins the
    bonds' in one power iteration: Δt is then the fixed point of Δt = 2/(√(Ω² + Γ²/4) + Γ/2),
    Ω² = λ_max(M⁻¹(spring(Δt)·K_unit + K_extra)), Γ = λ_unit·dashpot(Δt).
    """
    prescribed = np.isin(system.group, list(prescribed_groups))
    kw = dict(alpha=alpha, tangential=tangential, moments=moments, prescribed=prescribed)
    lam = unit_stiffness_eigenvalue(system, **kw)
    if extra is not None:
        return _critical_with_extra(system, law, lam, kw, extra)
    return _critical_for_law(lam, law)


def scaled_critical_time_step(system: BondedSystem, law: BondLaw, *, alpha: float = 1.0,
                              tangential: bool = True, moments: bool = False,
                              prescribed_groups=(), extra=None):
    """A function S -> :func:`critical_time_step` (s) of ``system`` with every mass and
    inertia × S, from one power iteration now (λ scales as 1/S). With ``extra`` (a term's
    linear restoring force, as in :func:`unit_stiffness_eigenvalue`) the term's own λ_extra
    (1/s²) is added to the bonds' ω²: λ_max of a sum is at most the sum, so Δt is at most √2
    short of the pair's (:func:`extra_eigenvalue`)."""
    prescribed = np.isin(system.group, list(prescribed_groups))
    kw = dict(alpha=alpha, tangential=tangential, moments=moments, prescribed=prescribed)
    lam = unit_stiffness_eigenvalue(system, **kw)
    lam_extra = extra_eigenvalue(system, extra, **kw)
    return lambda scale: _critical_for_law(lam / float(scale), law, lam_extra / float(scale))


def extra_eigenvalue(system: BondedSystem, extra, **kw) -> float:
    """λ_max (1/s²) of M⁻¹K_extra alone (``extra``: u (N, 3) m -> force (N, 3) N; None: 0)."""
    if extra is None:
        return 0.0
    return unit_stiffness_eigenvalue(system, **kw, spring=0.0, extra=extra)


def _critical_for_law(lam: float, law: BondLaw, extra_omega2: float = 0.0) -> float:
    """The root of Δt/Δt_crit(terms(Δt)) = 1 for unit eigenvalue ``lam`` (bisection in log Δt,
    the ratio grows with Δt), s; ``extra_omega2`` (1/s²) added to the bonds' ω²."""
    def critical(dt):
        return _critical_for_terms(lam, *law.stability_terms(dt), extra_omega2)

    def ratio(dt):
        return dt / critical(dt)

    lo = critical(0.0)  # glassy: a lower bound
    if not np.isfinite(lo):
        return lo
    if ratio(lo) >= 1.0:
        return lo
    hi = 2.0 * lo
    lo0 = lo
    while ratio(hi) < 1.0:
        lo, hi = hi, 2.0 * hi
        if hi > 1e12 * lo0:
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


def _critical_with_extra(system, law, lam_unit, kw, extra, tol=1e-9, max_iter=20) -> float:
    """The fixed point of :func:`critical_time_step` with a further stiffness (see there)."""
    dt = _critical_for_terms(lam_unit, *law.stability_terms(0.0))
    for _ in range(max_iter):
        spring, dashpot = law.stability_terms(dt)
        omega2 = unit_stiffness_eigenvalue(system, **kw, spring=spring, extra=extra)
        rate = lam_unit * dashpot
        new = float(2.0 / (np.sqrt(omega2 + 0.25 * rate ** 2) + 0.5 * rate))
        if abs(new - dt) <= tol * dt:
            return min(new, dt)
        dt = new
    return dt
