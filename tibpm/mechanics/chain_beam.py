"""Exact statics of a cantilever of bonded spheres, bending and twisting moments on: the
reference the engine's and the network solver's moments are checked against.

N + 1 equal spheres on a line, N bonds of rest length L (bond radius R_b, A = πR_b²,
I = πR_b⁴/4, law modulus k Pa, tangential factor α), sphere 0 clamped, a force F (N) normal
to the line on sphere N. The chain is statically determinate: bond b (spheres b − 1, b) carries
the shear force F and, at its contact point (the midpoint), the bending moment F (N − b + ½) L.
The bond model (bending moment k (I/L) Δθ, shear force α k (A/L) δ, δ = Δu − L θ̄ the gap the
joint's mean rotation θ̄ leaves) gives Δθ_b = F (N − b + ½) L²/(k I), δ = F L/(α k A), so

    θ_p = Σ_{b≤p} Δθ_b,  u_p = Σ_{b≤p} [½ L (θ_{b−1} + θ_b) + F L/(α k A)],

and at the tip θ_N = F (N L)²/(2 k I) (the continuum value, for every N) and
u_N = F L³/(k I) (N³/3 − N/12) + N F L/(α k A). Against Euler–Bernoulli with EI = k I,
F (N L)³/(3 k I), the chain's relative excess is (3I/(αAL²) − 1/4)/N²: its shear (Timoshenko's
κGA = α k A) and its discreteness, vanishing as N⁻².
"""

from __future__ import annotations

import numpy as np


def _geometry(bond_radius: float):
    return np.pi * bond_radius ** 4 / 4, np.pi * bond_radius ** 2


def deflection(n: int, force: float, length: float, bond_radius: float, k: float,
               alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """(u (N+1,) m, θ (N+1,) rad): every sphere's deflection along F and rotation, summed over
    the joints."""
    if n < 1 or alpha <= 0 or k <= 0:
        raise ValueError(f"chain n = {n}, alpha = {alpha}, k = {k}: expected n ≥ 1, α > 0, k > 0")
    inertia, area = _geometry(bond_radius)
    b = np.arange(1, n + 1)
    theta = np.concatenate([[0.0], np.cumsum(force * (n - b + 0.5) * length ** 2 / (k * inertia))])
    du = 0.5 * length * (theta[:-1] + theta[1:]) + force * length / (alpha * k * area)
    return np.concatenate([[0.0], np.cumsum(du)]), theta


def tip(n: int, force: float, length: float, bond_radius: float, k: float,
        alpha: float) -> tuple[float, float]:
    """(u_N m, θ_N rad) by the closed-form polynomials."""
    inertia, area = _geometry(bond_radius)
    u = (force * length ** 3 / (k * inertia) * (n ** 3 / 3 - n / 12)
         + n * force * length / (alpha * k * area))
    return float(u), float(force * (n * length) ** 2 / (2 * k * inertia))


def euler_bernoulli_tip(n: int, force: float, length: float, bond_radius: float,
                        k: float) -> float:
    """F ℓ³/(3 E I) (m) with ℓ = N L and EI = k I."""
    inertia, _ = _geometry(bond_radius)
    return float(force * (n * length) ** 3 / (3 * k * inertia))


def excess_constant(length: float, bond_radius: float, alpha: float) -> float:
    """c of u_N / u_EB − 1 = c / N²: 3I/(αAL²) − 1/4 (1)."""
    inertia, area = _geometry(bond_radius)
    return float(3 * inertia / (alpha * area * length ** 2) - 0.25)


def chain_system(n: int, radius: float, density: float):
    """The cantilever's sample: N + 1 touching spheres of ``radius`` (m) and ``density``
    (kg/m³) along x, bonded 0–1, …, (N−1)–N (area-matched, L = 2r), sphere 0 in group 1
    (the clamp)."""
    from tibpm.sample.system import build_system

    x = np.zeros((n + 1, 3))
    x[:, 0] = 2 * radius * np.arange(n + 1)
    box = np.array([[-radius] * 3, [(2 * n + 1) * radius, radius, radius]])
    group = np.zeros(n + 1, np.int32)
    group[0] = 1
    return build_system(x, np.full(n + 1, radius), density, 1.05, box, (False,) * 3, group)


def network_cantilever(system, k: float, alpha: float, force: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(u_y (N+1,) m, θ_z (N+1,) rad) of the linear bond network of ``system``
    (:func:`chain_system`; :func:`tibpm.mechanics.network_solver.bond_operators`, law modulus
    ``k`` Pa, tangential factor ``alpha``, moments on) with sphere 0's six dofs held and
    ``force`` (N) along y on the last sphere: a direct sparse solve of the Jacobi-scaled
    system (translations and rotations differ by L²; the chain's condition number grows as
    N⁴, which conjugate gradients would not resolve to round-off)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from tibpm.mechanics.network_solver import bond_operators

    stiff = k * bond_operators(system, alpha, tangential=True, moments=True).stiffness
    ndof = stiff.shape[0]
    free = np.arange(6, ndof)
    k_free = stiff[free][:, free]
    scale = sp.diags(1 / np.sqrt(k_free.diagonal()))
    rhs = np.zeros(ndof)
    rhs[ndof - 6 + 1] = force
    q = np.zeros(ndof)
    q[free] = scale @ spla.spsolve((scale @ k_free @ scale).tocsc(), scale @ rhs[free])
    q = q.reshape(-1, 6)
    return q[:, 1], q[:, 5]
