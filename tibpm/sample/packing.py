"""Particle packings: simple cubic, face-centred cubic and random packings (numpy only).

Every function returns ``(positions, radii, box)``: positions (N, 3) in m, radii (N,) in m and
the box lower/upper corners (2, 3) in m that the packing fills. Random packings are reproducible
from ``seed``.
"""

from __future__ import annotations

import numpy as np


def cubic_lattice(cells, radius: float, spacing: float | None = None):
    """Simple cubic lattice of ``cells = (nx, ny, nz)`` particles of one radius.

    spacing: centre distance in m (default 2·radius, touching spheres). The box spans
    [−spacing/2, (n − 1/2)·spacing] on each axis, so it tiles periodically.
    """
    n = np.asarray(cells, dtype=int)
    a = 2.0 * radius if spacing is None else float(spacing)
    grid = np.stack(np.meshgrid(*(np.arange(k) for k in n), indexing="ij"), axis=-1)
    x = grid.reshape(-1, 3).astype(float) * a
    box = np.array([-0.5 * a * np.ones(3), (n - 0.5) * a])
    return x, np.full(len(x), float(radius)), box


def fcc_lattice(cells, radius: float):
    """Face-centred cubic lattice of touching spheres: 4 particles per cubic cell of edge
    a = 2√2·radius, ``cells = (nx, ny, nz)`` unit cells."""
    n = np.asarray(cells, dtype=int)
    a = 2.0 * np.sqrt(2.0) * radius
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    grid = np.stack(np.meshgrid(*(np.arange(k) for k in n), indexing="ij"), axis=-1)
    corners = grid.reshape(-1, 3).astype(float) * a
    x = (corners[:, None, :] + basis[None, :, :]).reshape(-1, 3) + 0.25 * a
    box = np.array([np.zeros(3), n * a])
    return x, np.full(len(x), float(radius)), box


def random_packing(box_size, solid_fraction: float, radius_mean: float,
                   radius_std: float = 0.0, seed: int = 0, periodic=(False, False, False),
                   relax_iterations: int = 400, sizes=None):
    """Random packing of spheres with radii ~ Normal(radius_mean, radius_std) (truncated to
    ±2σ), or drawn from ``sizes`` (a distribution of :mod:`tibpm.sample.size_distributions`,
    which then replaces radius_mean and radius_std), filling a box of ``box_size`` (3,) m at
    the target ``solid_fraction`` (the drawn radii scaled by one factor to meet it exactly).

    Particles are placed uniformly at random and then pushed apart by repeated overlap removal
    (a soft-sphere relaxation on a cell list) until the largest overlap is below 1 % of the
    mean radius. Reproducible from ``seed``. The particles are numbered along the box (slabs of
    one largest diameter across its longest axis, rows across the next), so that bonded
    particles have nearby indices: the step sweeps them while they are in the cache
    (tibpm/engine/step_paths/domain_plan.py).
    """
    from tibpm.sample.bonding import candidate_pairs
    from tibpm.sample.size_distributions import NormalRadii

    sizes = NormalRadii(radius_mean, radius_std) if sizes is None else sizes
    radius_mean = sizes.mean
    rng = np.random.default_rng(seed)
    size = np.asarray(box_size, dtype=float)
    volume = float(np.prod(size))
    if not 0.0 < solid_fraction < 0.74:
        raise ValueError(f"solid_fraction = {solid_fraction}: expected 0 < φ < 0.74")
    n = max(2, int(round(solid_fraction * volume / sizes.mean_volume())))
    r = sizes.draw(rng, n)
    r *= (solid_fraction * volume / np.sum(4.0 / 3.0 * np.pi * r ** 3)) ** (1.0 / 3.0)
    periodic = np.asarray(periodic, dtype=bool)
    lo = np.where(periodic, 0.0, r.max())
    x = lo + rng.random((n, 3)) * (size - 2 * lo)
    for _ in range(relax_iterations):
        i, j, d = candidate_pairs(x, 2 * r.max(), size, periodic)
        dist = np.linalg.norm(d, axis=1)
        overlap = r[i] + r[j] - dist
        hit = overlap > 0
        if not hit.any() or overlap[hit].max() < 0.01 * radius_mean:
            break
        i, j, d, dist, overlap = i[hit], j[hit], d[hit], dist[hit], overlap[hit]
        push = (0.5 * overlap / np.maximum(dist, 1e-30))[:, None] * d
        disp = np.zeros_like(x)
        np.add.at(disp, i, -push)
        np.add.at(disp, j, push)
        x += 0.6 * disp
        x = np.where(periodic, np.mod(x, size), np.clip(x, r[:, None], size - r[:, None]))
    order = spatial_order(x, 2.0 * r.max(), size)
    box = np.array([np.zeros(3), size])
    return x[order], r[order], box


def spatial_order(x: np.ndarray, cell: float, size) -> np.ndarray:
    """(N,) permutation numbering the positions x (N, 3) m slab by slab: cells of edge ``cell``
    (m), the longest axis of the box ``size`` (3,) m slowest, the shortest fastest."""
    axes = np.argsort(np.asarray(size, dtype=float))  # shortest first
    c = np.floor(np.asarray(x) / cell).astype(np.int64)
    return np.lexsort(tuple(c[:, a] for a in axes))
