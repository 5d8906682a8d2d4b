"""VTK particle files for ParaView, written with meshio (no Taichi).

One snapshot is two files: ``STEM_particles_NNN.vtu`` (vertex cells at the particle centres;
point arrays ``radius`` m, ``velocity`` m/s (3), ``displacement`` m (3)) and
``STEM_bonds_NNN.vtu`` (a line cell per intact bond between its particles' centres; cell
arrays ``normal_force`` N (the bond's axial force, positive in tension), ``force`` N (3, on
particle i; j takes minus it), ``broken`` 0/1). In ParaView: Glyph (sphere, scale by ``radius``) on the
particles, Tube on the bonds coloured by ``normal_force``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: the arrays each file holds (a test opens the files and checks these names)
PARTICLE_ARRAYS = ("radius", "velocity", "displacement")
BOND_ARRAYS = ("normal_force", "force", "broken")


def write_snapshot(out_dir, stem: str, index: int, position, radius, velocity, reference,
                   bond_i, bond_j, bond_force, bond_normal, broken=None) -> list[Path]:
    """Write the two files of snapshot ``index``; return their paths. position, velocity,
    reference (N, 3) m, m/s, m; radius (N,) m; bond_i, bond_j (B,) particle indices;
    bond_force (B, 3) N, the force on particle i of each bond; bond_normal (B,) N, its normal
    force, positive in tension (``Simulation.bond_forces()``); broken (B,) bool or None."""
    import meshio

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    x = np.asarray(position, float)
    n = len(x)
    vertices = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    particles = meshio.Mesh(x, vertices, point_data={
        "radius": np.asarray(radius, float), "velocity": np.asarray(velocity, float),
        "displacement": x - np.asarray(reference, float)})
    broken = np.zeros(len(bond_i), bool) if broken is None else np.asarray(broken, bool)
    lines = np.stack([np.asarray(bond_i), np.asarray(bond_j)], axis=1).astype(np.int64)
    bonds = meshio.Mesh(x, [("line", lines)], cell_data={
        "normal_force": [np.asarray(bond_normal, float)],
        "force": [np.asarray(bond_force, float).reshape(-1, 3)],
        "broken": [broken.astype(np.int32)]})
    paths = [out / f"{stem}_particles_{index:03d}.vtu", out / f"{stem}_bonds_{index:03d}.vtu"]
    meshio.write(paths[0], particles)
    meshio.write(paths[1], bonds)
    return paths
