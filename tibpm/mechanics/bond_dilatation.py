"""The volumetric (dilatation) term's geometry and linear mechanics, in numpy: the one home of
its formulas, used by the Taichi term (:mod:`tibpm.engine.terms.volumetric`), the stable time
step (:mod:`tibpm.mechanics.stable_dt`) and the tests.

A state-based many-body term after the linear peridynamic solid (Silling et al. 2007; LAMMPS
PERI ``peri/lps``), keeping only its dilatational part (the deviatoric response stays with
the bond laws). For particle i with bonds b to neighbours j (rest length L_b, extension
e_b = |x_j − x_i| − L_b):

    weighted length   m_i = Σ_b L_b²                         (m²)
    dilatation        θ_i = (3/m_i) Σ_b L_b e_b = Σ_b c_ib e_b,   c_ib = 3 L_b/m_i   (1)
                      (weights "lps"; weights "exact": c_i the least-norm solution of
                      Σ_b c_ib L_b n_b n_bᵀ = I over i's bonds, so that θ_i = tr ε for every
                      affine ε, where the bonds span the six strains; else LPS's)
    energy            U   = Σ_i ½ K V_i θ_i²                 (J)

with K the bulk modulus of the term (Pa) and V_i the particle's share of the sample volume
(m³, Σ V_i = sample volume). Under an affine strain ε, e_b = L_b n_b·ε·n_b to first order and
θ_i = 3 S_i : ε with S_i = Σ_b L_b² n_b n_bᵀ/m_i (trace 1); where the neighbourhood is
isotropic (S_i = I/3: the cubic lattice, and on average a random packing) θ_i = tr ε, so the
term adds K to the bulk modulus and nothing to the shear modulus.

Forces, as −∂U/∂x: each bond carries the tension T_b = ∂U/∂e_b = K (V_i θ_i c_ib +
V_j θ_j c_jb) along its axis n_b (from i to j): +T_b n_b on i, −T_b n_b on j.

Stable time step: the term's stiffness is the Hessian H = Σ_i K V_i g_i g_iᵀ (g_i = ∂θ_i/∂x,
a vector over the particles' displacements), positive semi-definite; velocity Verlet with the
bonds is stable while Δt < 2/ω_max, ω_max² the largest eigenvalue of M⁻¹(K_bonds + H), found by
the same power iteration as the bonds alone (:func:`tibpm.mechanics.stable_dt.critical_time_step`,
``extra=``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tibpm.sample.periodic_image import bond_vectors
from tibpm.laws.params import plain


@dataclass(frozen=True)
class Neighbourhood:
    """Per particle: weighted length m (N,) m² and volume (N,) m³; per bond: c_i, c_j (B,)
    1/m, the coefficients of the bond's extension in θ_i and θ_j."""

    weight: np.ndarray
    volume: np.ndarray
    c_i: np.ndarray
    c_j: np.ndarray


def particle_volumes(system, sample_volume: float | None = None) -> np.ndarray:
    """(N,) m³: each particle's share of the sample volume, proportional to r³. The sample
    volume defaults to the box's (the cell of a periodic sample)."""
    vol = float(np.prod(system.box_size)) if sample_volume is None else float(sample_volume)
    if not (np.isfinite(vol) and vol > 0):
        raise ValueError(f"volumetric: sample volume = {plain(vol)!r} m³: expected a positive "
                         "number")
    r3 = system.radius ** 3
    return vol * r3 / np.sum(r3)


def neighbourhood(system, volumes: np.ndarray | None = None, weights: str = "lps") -> Neighbourhood:
    """The neighbourhoods of ``system``'s bonds (see the module text; ``weights`` "lps" or
    "exact"); a particle without bonds gets m = 0 and no dilatation."""
    if weights not in ("lps", "exact"):
        raise ValueError(f"volumetric weights = {weights!r}: expected 'lps' or 'exact'")
    n, i, j, L = system.n_particles, system.bond_i, system.bond_j, system.rest_length
    weight = np.bincount(i, L ** 2, n) + np.bincount(j, L ** 2, n)
    volume = particle_volumes(system) if volumes is None else np.asarray(volumes, float)
    if volume.shape != (n,) or not np.all(volume > 0):
        raise ValueError(f"volumetric: particle volumes must be {n} positive numbers (m³)")
    safe = np.where(weight > 0, weight, 1.0)
    c_i, c_j = 3.0 * L / safe[i], 3.0 * L / safe[j]
    if weights == "exact":
        d = bond_vectors(system, system.position)
        _exact_weights(n, i, j, L, d / np.linalg.norm(d, axis=1)[:, None], c_i, c_j)
    return Neighbourhood(weight, volume, c_i, c_j)



def _exact_weights(n, i, j, L, nvec, c_i, c_j) -> None:
    """Overwrite c_i, c_j (B,) with the least-norm c solving Σ_b c_b L_b n_b n_bᵀ = I over each
    particle's bonds, where those span the six strains (see the module text)."""
    ends = np.concatenate([i, j])
    slot_of = np.concatenate([np.arange(len(i)), np.arange(len(j))])
    side = np.concatenate([np.zeros(len(i), int), np.ones(len(j), int)])
    order = np.argsort(ends, kind="stable")
    counts = np.bincount(ends, minlength=n)
    z = int(counts.max(initial=0))
    if z < 6:
        return
    start = np.concatenate([[0], np.cumsum(counts)[:-1]])
    rank = np.arange(len(ends)) - start[ends[order]]
    a = np.zeros((n, 6, z))
    b_sorted = slot_of[order]
    nn = nvec[b_sorted]
    voigt = np.stack([nn[:, 0] ** 2, nn[:, 1] ** 2, nn[:, 2] ** 2, 2 * nn[:, 1] * nn[:, 2],
                      2 * nn[:, 0] * nn[:, 2], 2 * nn[:, 0] * nn[:, 1]], 1) * L[b_sorted, None]
    a[ends[order], :, rank] = voigt
    target = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    sv = np.linalg.svd(a, compute_uv=False)
    spans = (counts >= 6) & (sv[:, -1] > 1e-8 * sv[:, 0])
    w = np.einsum("pzs,s->pz", np.linalg.pinv(a[spans]), target)
    full = np.zeros((n, z))
    full[spans] = w
    keep = spans[ends[order]]
    weights = full[ends[order], rank]
    for s_val, arr in ((0, c_i), (1, c_j)):
        sel = keep & (side[order] == s_val)
        arr[b_sorted[sel]] = weights[sel]


def dilatation(system, nbh: Neighbourhood, position: np.ndarray) -> np.ndarray:
    """θ (N,): equation (1) at ``position`` (N, 3) m."""
    ext = np.linalg.norm(bond_vectors(system, position), axis=1) - system.rest_length
    n = system.n_particles
    return (np.bincount(system.bond_i, nbh.c_i * ext, n)
            + np.bincount(system.bond_j, nbh.c_j * ext, n))


def energy(system, nbh: Neighbourhood, bulk_modulus: float, position: np.ndarray) -> float:
    """U = Σ ½ K V θ² (J)."""
    theta = dilatation(system, nbh, position)
    return float(0.5 * bulk_modulus * np.sum(nbh.volume * theta ** 2))


def forces(system, nbh: Neighbourhood, bulk_modulus: float, position: np.ndarray) -> np.ndarray:
    """(N, 3) N: −∂U/∂x, the bond tensions T_b along n_b."""
    theta = dilatation(system, nbh, position)
    i, j = system.bond_i, system.bond_j
    d = bond_vectors(system, position)
    nvec = d / np.linalg.norm(d, axis=1)[:, None]
    tension = bulk_modulus * (nbh.volume[i] * theta[i] * nbh.c_i
                              + nbh.volume[j] * theta[j] * nbh.c_j)
    f = np.zeros((system.n_particles, 3))
    np.add.at(f, i, tension[:, None] * nvec)
    np.add.at(f, j, -tension[:, None] * nvec)
    return f


def linear_restoring(system, nbh: Neighbourhood, bulk_modulus: float):
    """u (N, 3) m -> −H u (N, 3) N: the term's linearised force at the rest positions."""
    i, j = system.bond_i, system.bond_j
    d = bond_vectors(system, system.position)
    nvec = d / np.linalg.norm(d, axis=1)[:, None]
    n = system.n_particles

    def restoring(u):
        de = np.einsum("bc,bc->b", u[j] - u[i], nvec)
        theta = np.bincount(i, nbh.c_i * de, n) + np.bincount(j, nbh.c_j * de, n)
        tension = bulk_modulus * (nbh.volume[i] * theta[i] * nbh.c_i
                                  + nbh.volume[j] * theta[j] * nbh.c_j)
        f = np.zeros((n, 3))
        np.add.at(f, i, tension[:, None] * nvec)
        np.add.at(f, j, -tension[:, None] * nvec)
        return f

    return restoring


def bulk_modulus_for_poisson(shear_modulus: float, bonds_bulk_modulus: float,
                             poisson_ratio: float) -> float:
    """K of the term (Pa) that brings a material whose bonds give shear modulus G and bulk
    modulus K_b (Pa) to Poisson's ratio ν, for a term that adds K to the bulk modulus and
    nothing to the shear modulus: K_b + K = 2G(1 + ν)/(3(1 − 2ν)). Raises when the bonds alone
    are already stiffer in bulk than ν asks for."""
    nu = float(poisson_ratio)
    if not (-1.0 < nu < 0.5):
        raise ValueError(f"volumetric poisson_ratio = {plain(poisson_ratio)!r}: expected -1 < "
                         "ν < 0.5")
    target = 2.0 * shear_modulus * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))
    k = target - bonds_bulk_modulus
    if k < 0:
        raise ValueError(f"volumetric poisson_ratio = {nu:g}: the bonds alone give bulk modulus "
                         f"{bonds_bulk_modulus:.4g} Pa, above the {target:.4g} Pa that ν asks "
                         "for with their shear modulus; choose a larger ν")
    return float(k)
