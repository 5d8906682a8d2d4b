"""Cell-list neighbour search and bond creation (numpy, run once when a scene is built).

The search bins particles into cubic cells no smaller than the cut-off and compares each
particle only with the particles of its own and the adjacent cells: O(N) work and memory for a
packing of bounded density, never O(N²). Periodic axes use the minimum image.
"""

from __future__ import annotations

import itertools

import numpy as np

from tibpm.sample.periodic_image import wrap


def _minimum_image(d, box_size, periodic):
    """(..., 3) differences wrapped to their nearest image on the periodic axes."""
    d = np.array(d, dtype=float)
    for a in range(3):
        if periodic[a]:
            d[..., a] = wrap(d[..., a], box_size[a], np.round)
    return d


def candidate_pairs(x, cutoff: float, box_size=None, periodic=(False, False, False)):
    """All pairs i < j closer than ``cutoff`` (m).

    x: (N, 3) positions in m. box_size: (3,) periodic lengths in m (used on periodic axes,
    whose positions are taken modulo the length, the box starting at 0). Returns
    ``(i, j, d)`` with i, j (P,) int64 and d (P, 3) = x_j − x_i (minimum image), in m.
    """
    x = np.asarray(x, dtype=float)
    periodic = np.asarray(periodic, dtype=bool)
    box_size = np.zeros(3) if box_size is None else np.asarray(box_size, dtype=float)
    if np.any(periodic & (box_size < 2 * cutoff)):
        raise ValueError(f"periodic box {box_size.tolist()} m is shorter than twice the "
                         f"neighbour cut-off {cutoff} m")
    xw = np.where(periodic, np.mod(x, np.where(periodic, box_size, 1.0)), x)
    origin = np.where(periodic, 0.0, xw.min(axis=0))
    span = np.where(periodic, box_size, xw.max(axis=0) - origin + 1e-12 * max(cutoff, 1e-30))
    ncell = np.maximum(1, np.floor(span / cutoff).astype(np.int64))
    size = span / ncell
    c = np.clip(np.floor((xw - origin) / size).astype(np.int64), 0, ncell - 1)
    flat = (c[:, 0] * ncell[1] + c[:, 1]) * ncell[2] + c[:, 2]
    order = np.argsort(flat, kind="stable")
    count = np.bincount(flat, minlength=int(np.prod(ncell)))
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    offsets_per_axis = []
    for a in range(3):
        if periodic[a] and ncell[a] < 3:
            offsets_per_axis.append(range(int(ncell[a])))  # every cell once
        else:
            offsets_per_axis.append((-1, 0, 1))
    out_i, out_j, out_d = [], [], []
    particle = np.arange(len(x))
    for off in itertools.product(*offsets_per_axis):
        nb = c + np.asarray(off)
        valid = np.ones(len(x), dtype=bool)
        for a in range(3):
            if periodic[a]:
                nb[:, a] %= ncell[a]
            else:
                valid &= (nb[:, a] >= 0) & (nb[:, a] < ncell[a])
        nbf = (nb[:, 0] * ncell[1] + nb[:, 1]) * ncell[2] + nb[:, 2]
        reps = np.where(valid, count[np.where(valid, nbf, 0)], 0)
        total = int(reps.sum())
        if total == 0:
            continue
        pi = np.repeat(particle, reps)
        first = np.repeat(np.where(valid, start[np.where(valid, nbf, 0)], 0), reps)
        local = np.arange(total) - np.repeat(np.cumsum(reps) - reps, reps)
        pj = order[first + local]
        keep = pi < pj
        pi, pj = pi[keep], pj[keep]
        d = _minimum_image(x[pj] - x[pi], box_size, periodic)
        close = np.einsum("ij,ij->i", d, d) < cutoff * cutoff
        out_i.append(pi[close])
        out_j.append(pj[close])
        out_d.append(d[close])
    if not out_i:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    i, j, d = np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_d)
    key = np.lexsort((j, i))
    return i[key], j[key], d[key]


def find_bonds(x, radius, bond_lambda: float, box_size=None, periodic=(False, False, False)):
    """Bonds by the increased-radii rule |x_j − x_i| < λ (r_i + r_j).

    Returns ``(i, j, rest_length)``: (B,) int64, (B,) int64 with i < j, and (B,) m, sorted by
    (i, j).
    """
    if bond_lambda < 1.0:
        raise ValueError(f"bond lambda = {bond_lambda}: expected λ ≥ 1")
    r = np.asarray(radius, dtype=float)
    i, j, d = candidate_pairs(x, bond_lambda * 2.0 * r.max(), box_size, periodic)
    dist = np.linalg.norm(d, axis=1)
    keep = dist < bond_lambda * (r[i] + r[j])
    return i[keep], j[keep], dist[keep]


def brute_force_bonds(x, radius, bond_lambda: float, box_size=None,
                      periodic=(False, False, False)):
    """O(N²) reference for :func:`find_bonds` (tests only; small N)."""
    x = np.asarray(x, dtype=float)
    r = np.asarray(radius, dtype=float)
    periodic = np.asarray(periodic, dtype=bool)
    box_size = np.zeros(3) if box_size is None else np.asarray(box_size, dtype=float)
    d = _minimum_image(x[None, :, :] - x[:, None, :], box_size, periodic)
    dist = np.linalg.norm(d, axis=2)
    ii, jj = np.nonzero(np.triu(dist < bond_lambda * (r[:, None] + r[None, :]), k=1))
    return ii, jj, dist[ii, jj]


def bond_radius(rest_length, r_i, r_j, mode: str = "area_matched", fraction: float = 1.0):
    """Bond radius R_b in m: ``area_matched`` gives πR_b² = L², ``fraction`` gives
    R_b = fraction · min(r_i, r_j)."""
    if mode == "area_matched":
        return np.asarray(rest_length, dtype=float) / np.sqrt(np.pi)
    if mode == "fraction":
        return fraction * np.minimum(r_i, r_j)
    raise ValueError(f"bond radius mode = {mode!r}: expected 'area_matched' or 'fraction'")
