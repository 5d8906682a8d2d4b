"""A volume-conserving dilatation for the nearly incompressible material, in numpy: the one
home of the nodal-volume term's geometry and linear mechanics (the Taichi term:
:mod:`tibpm.engine.terms.nodal_volume`; the static oracle: ``bond_network.homogenise``).

Why not the bonds: a particle dilatation built from its own bonds' extensions
(:mod:`tibpm.mechanics.bond_dilatation`, LPS) does not add up to the sample's volume change for a non-affine
displacement, so under a volumetric strain the particles relax it away and ν stalls near 0.45
on a random packing (``results/volumetric.md``). Here the volume is that of a tessellation:

- the Delaunay tetrahedra t of the particle centres (periodic images on periodic axes), with
  volumes V_t = (x₁ − x₀)·((x₂ − x₀) × (x₃ − x₀))/6, tile the sample;
- node volumes (averaged nodal volume, Bonet & Burton 1998) v_i = Σ_{t∋i} V_t/4, at rest v0_i;
  Σ_i v_i is the sample's volume for every displacement field, so Σ_i (v_i − v0_i) is exactly
  its change and cannot be relaxed away;
- the node's volume ratio J_i = v_i/v0_i (J − 1 = tr ε for every affine strain ε, at every node);
- energy U = Σ_i ½ K v0_i (J_i − 1)² (J), K the term's bulk modulus (Pa);
- forces −∂U/∂x_a = −Σ_{t∋a} p̄_t ∂V_t/∂x_a with p_i = K (J_i − 1) and p̄_t the mean of p over
  t's four nodes, ∂V_t/∂x₁ = (x₂ − x₀) × (x₃ − x₀)/6 (and cyclically; ∂V_t/∂x₀ = −Σ of the
  other three);
- its stiffness H = Σ_i K v0_i g_i g_iᵀ, g_i = ∂J_i/∂x, positive semi-definite; the stable step
  comes from the power iteration over bonds and term together
  (:func:`tibpm.mechanics.stable_dt.critical_time_step` with ``extra=``).

Under an affine strain the term adds K to the bulk modulus and nothing to the shear modulus;
non-affine relaxation under shear is constrained by it (the node volumes must stay) and
stiffens shear a little, which :mod:`tibpm.mechanics.volumetric_targets` solves for. The
tessellation is made once, at rest: large flows that turn a tetrahedron inside out need a new
one (not done).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product

import numpy as np


@dataclass(frozen=True)
class Tetrahedra:
    """nodes (T, 4) int particle indices; shifts (T, 4, 3) int: the periodic image of each node
    relative to node 0 (in box lengths, at rest); volume0 (T,) m³; node_volume0
    (N,) m³ (v0)."""

    nodes: np.ndarray
    shifts: np.ndarray
    volume0: np.ndarray  # signed; ≥ 0 but for flat ones at round-off
    node_volume0: np.ndarray


def tetrahedra(system) -> Tetrahedra:
    """The Delaunay tetrahedra of ``system``'s particle centres (periodic images on its periodic
    axes, each periodic tetrahedron once). Flat ones (coplanar nodes, as a lattice has) stay:
    their volume is zero but not its gradient, and the tiling's Σ δV_t = δV_sample needs them."""
    from scipy.spatial import Delaunay

    x, size, n = system.position, system.box_size, system.n_particles
    per = np.asarray(system.periodic, bool)
    offsets = np.array([s for s in product(*[(-1, 0, 1) if p else (0,) for p in per])])
    # a lattice's points are cospherical: the same tiny perturbation of every image makes the
    # tessellation unique and the same in every image (volumes are of the true positions)
    jiggle = np.random.default_rng(12345).uniform(-1e-7, 1e-7, x.shape) * np.min(size)
    points = ((x + jiggle)[None] + (offsets * size)[:, None]).reshape(-1, 3)
    image = np.repeat(offsets, n, axis=0)
    index = np.tile(np.arange(n), len(offsets))
    simplices = Delaunay(points, qhull_options="Qbb Qc").simplices
    central = np.all(offsets == 0, axis=1).nonzero()[0][0]
    keep = np.any(simplices // n == central, axis=1)
    simplices = simplices[keep]
    # each periodic tetrahedron once: nodes sorted, shifts relative to the first
    idx, img = index[simplices], image[simplices]
    order = np.argsort(idx, axis=1, kind="stable")
    idx = np.take_along_axis(idx, order, 1)
    img = np.take_along_axis(img, order[..., None], 1)
    img = img - img[:, :1]
    key = np.concatenate([idx, img.reshape(len(idx), -1)], 1)
    _, first = np.unique(key, axis=0, return_index=True)
    idx, img = idx[first], img[first]
    def signed(pos):
        p = pos[idx] + img * size
        return np.einsum("ti,ti->t", p[:, 1] - p[:, 0],
                         np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])) / 6.0

    flip = signed(x + jiggle) < 0
    idx[flip, 2:4], img[flip, 2:4] = idx[flip][:, [3, 2]], img[flip][:, [3, 2]]
    vol = signed(x)
    node_vol = np.bincount(idx.ravel(), np.repeat(vol / 4.0, 4), n)
    if np.any(node_vol <= 0):
        raise ValueError(f"nodal volume: {int(np.sum(node_vol <= 0))} particles are in no "
                         "tetrahedron (isolated particles?)")
    return Tetrahedra(idx.astype(np.int32), img.astype(np.int32), vol, node_vol)


def corners(system, tets: Tetrahedra, position: np.ndarray) -> np.ndarray:
    """(T, 4, 3) m: each tetrahedron's corners, node 0 as it is and the others at the image
    nearest to it (periodic axes)."""
    from tibpm.sample.periodic_image import wrap

    p = position[tets.nodes]
    rel = p - p[:, :1]
    size = system.box_size
    for a in range(3):
        if system.periodic[a]:
            rel[..., a] = wrap(rel[..., a], size[a], np.round)
    return p[:, :1] + rel


def volume_gradients(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Volumes (T,) m³ and ∂V/∂x of each corner (T, 4, 3) m² of tetrahedra with corners c."""
    e1, e2, e3 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], c[:, 3] - c[:, 0]
    g1, g2, g3 = np.cross(e2, e3) / 6.0, np.cross(e3, e1) / 6.0, np.cross(e1, e2) / 6.0
    grad = np.stack([-(g1 + g2 + g3), g1, g2, g3], 1)
    return np.einsum("ti,ti->t", e1, g1), grad


def volume_ratio(system, tets: Tetrahedra, position: np.ndarray) -> np.ndarray:
    """J (N,) at ``position`` (N, 3) m."""
    vol, _ = volume_gradients(corners(system, tets, position))
    v = np.bincount(tets.nodes.ravel(), np.repeat(vol / 4.0, 4), system.n_particles)
    return v / tets.node_volume0


def energy(system, tets: Tetrahedra, bulk_modulus: float, position: np.ndarray) -> float:
    j = volume_ratio(system, tets, position)
    return float(0.5 * bulk_modulus * np.sum(tets.node_volume0 * (j - 1.0) ** 2))


def forces(system, tets: Tetrahedra, bulk_modulus: float, position: np.ndarray) -> np.ndarray:
    """(N, 3) N: −∂U/∂x."""
    c = corners(system, tets, position)
    vol, grad = volume_gradients(c)
    v = np.bincount(tets.nodes.ravel(), np.repeat(vol / 4.0, 4), system.n_particles)
    p = bulk_modulus * (v / tets.node_volume0 - 1.0)
    p_mean = p[tets.nodes].mean(axis=1)
    f = np.zeros((system.n_particles, 3))
    np.add.at(f, tets.nodes.ravel(), (-p_mean[:, None, None] * grad).reshape(-1, 3))
    return f


def dilatation_operator(system, tets: Tetrahedra):
    """(N, 3N) sparse: the linearised J − 1 of unit nodal displacements (u_a, x, y, z of node
    a in columns 3a..3a + 2) at rest."""
    import scipy.sparse as sp

    _, grad = volume_gradients(corners(system, tets, system.position))
    n, t = system.n_particles, len(tets.nodes)
    rows = np.repeat(tets.nodes, 12, axis=1).reshape(t, 4, 4, 3)  # row node i of t
    cols = (3 * tets.nodes[:, None, :, None] + np.arange(3)).repeat(4, axis=1)
    vals = np.broadcast_to(grad[:, None] / 4.0, (t, 4, 4, 3))
    op = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(n, 3 * n))
    return sp.diags(1.0 / tets.node_volume0) @ op


def linear_restoring(system, tets: Tetrahedra, bulk_modulus: float):
    """u (N, 3) m -> −H u (N, 3) N at rest."""
    op = dilatation_operator(system, tets)
    w = bulk_modulus * tets.node_volume0

    def restoring(u):
        j = op @ u.ravel()
        return -(op.T @ (w * j)).reshape(-1, 3)

    return restoring
