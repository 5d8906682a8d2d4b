"""Reference volumes carried across a re-tessellation (numpy): the rule of the flowing
nodal-volume term (:mod:`tibpm.engine.terms.flowing_volume`).

When the particles' tetrahedra are rebuilt from their present centres, each particle keeps its
dilatation J_i = v_i/v0_i (node volume over reference node volume, both m³, on the old
tessellation): the new reference volume is v0'_i = c v'_i/J_i, v'_i its node volume on the new
tessellation, and c the one factor that keeps the sample's reference volume Σ v0 unchanged (the
mass balance: the particles' volume at rest does not change by being re-tiled), or, given the
material's volume V_m, that makes Σ v0 = V_m − the shell of the present hull: the tetrahedra
tile only the convex hull of the centres, the material reaches a radius r beyond it
(:func:`shelled_hull_volume`), and a sample that flattens or spreads changes that shell's share.
"""

from __future__ import annotations

import numpy as np


def carried_reference_volumes(volume_old, reference_old, volume_new,
                              total: float | None = None) -> np.ndarray:
    """v0' (N,) m³ of the rule above, from the node volumes v (N,) and reference volumes v0
    (N,) on the old tessellation and the node volumes v' (N,) on the new one (all m³, > 0);
    ``total`` (m³): Σ v0' (default Σ v0)."""
    v, v0, v_new = (np.asarray(a, float) for a in (volume_old, reference_old, volume_new))
    if np.any(v <= 0) or np.any(v0 <= 0) or np.any(v_new <= 0):
        bad = int(np.sum((v <= 0) | (v0 <= 0) | (v_new <= 0)))
        raise ValueError(f"carried reference volumes: {bad} particles with a node volume ≤ 0")
    carried = v_new * v0 / v
    return carried * ((v0.sum() if total is None else float(total)) / carried.sum())


def shelled_hull_volume(centres, shell: float) -> float:
    """The volume (m³) of the convex hull of the particle centres (N, 3) m dilated by ``shell``
    (m, the mean radius): Steiner's formula V + S r + M r² + (4π/3) r³, S the hull's area, M
    half the sum over its edges of length × exterior dihedral angle (coplanar facets: 0)."""
    from scipy.spatial import ConvexHull

    hull = ConvexHull(np.asarray(centres, float))
    normals = hull.equations[:, :3]
    mean_curvature = 0.0
    for a, nbrs in enumerate(hull.neighbors):
        for b in nbrs:
            if b <= a:
                continue
            edge = np.intersect1d(hull.simplices[a], hull.simplices[b])
            length = np.linalg.norm(hull.points[edge[0]] - hull.points[edge[1]])
            angle = np.arccos(np.clip(normals[a] @ normals[b], -1.0, 1.0))
            mean_curvature += 0.5 * length * angle
    r = float(shell)
    return float(hull.volume + hull.area * r + mean_curvature * r ** 2
                 + 4.0 * np.pi / 3.0 * r ** 3)


def hull_shell_volume(centres, shell: float) -> float:
    """The volume (m³) between the convex hull of the centres (N, 3) m and its parallel body at
    ``shell`` (m): :func:`shelled_hull_volume` less the hull's own volume."""
    from scipy.spatial import ConvexHull

    return shelled_hull_volume(centres, shell) - float(ConvexHull(np.asarray(centres, float)).volume)

