"""The flowing nodal-volume term: the nodal-volume term (:mod:`tibpm.engine.terms.nodal_volume`)
whose tetrahedra are rebuilt from the present particle centres every ``every`` steps, so that
it follows particles that change neighbours and never holds an inverted tetrahedron. At each
rebuild every particle keeps its dilatation and the sample its reference volume
(:mod:`tibpm.mechanics.flowing_volumes`); with ``shell`` r > 0 (m) the reference volume it
holds is the material's, the parallel body of the centres' hull at r, not the hull's alone. The
tetrahedra tile the convex hull of the centres: a sample that is not convex is not followed.
The tetrahedra live in a field of fixed capacity,
padded with tetrahedra of four equal nodes (zero volume and gradient: no force).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from tibpm.engine.terms.nodal_volume import NodalVolume
from tibpm.mechanics import node_volumes as geometry
from tibpm.mechanics.flowing_volumes import (carried_reference_volumes, hull_shell_volume,
                                             shelled_hull_volume)
from tibpm.laws.params import plain


class FlowingNodalVolume(NodalVolume):
    """bulk_modulus: K (Pa); every: steps between rebuilds of the tetrahedra (≥ 1);
    capacity: tetrahedra the field holds, per particle; shell: r (m) of the material beyond the
    centres' hull (0: the hull's volume is held)."""

    name = "flowing_nodal_volume"

    def __init__(self, bulk_modulus: float, every: int = 20, capacity: float = 8.0,
                 shell: float = 0.0):
        super().__init__(bulk_modulus)
        if not (np.isfinite(shell) and shell >= 0):
            raise ValueError(f"flowing_nodal_volume shell = {plain(shell)!r}: expected ≥ 0 (m)")
        self.shell = float(shell)
        if not (isinstance(every, (int, np.integer)) and every >= 1):
            raise ValueError(f"flowing_nodal_volume every = {plain(every)!r}: expected an integer "
                             "≥ 1 (steps)")
        self.every, self.capacity = int(every), float(capacity)
        self.rebuilds, self.rebuild_seconds = 0, 0.0

    def allocate(self, sim):
        import taichi as ti

        n = sim.system.n_particles
        self.capacity_tets = int(np.ceil(self.capacity * n))
        self.nodes = ti.Vector.field(4, ti.i32, self.capacity_tets)
        self.v0, self.v = ti.field(ti.f64, n), ti.field(ti.f64, n)
        self.k, self.sums = ti.field(ti.f64, ()), ti.field(ti.f64, ())
        self.k[None] = self.bulk_modulus
        self.reset(sim)

    def reset(self, sim):
        """The tetrahedra and reference volumes of the system at rest."""
        self.tets = geometry.tetrahedra(sim.system)
        self._check_capacity(len(self.tets.nodes))
        self.nodes.from_numpy(self._padded(self.tets.nodes))
        self.v0.from_numpy(self.tets.node_volume0)
        self.next_rebuild = getattr(sim, "step_count", 0) + self.every
        self.rebuilds, self.rebuild_seconds = 0, 0.0
        self.material_volume = (shelled_hull_volume(sim.system.position, self.shell)
                                if self.shell > 0 else None)

    def _check_capacity(self, count: int):
        if count > self.capacity_tets:
            raise ValueError(f"flowing_nodal_volume: {count} tetrahedra exceed the capacity "
                             f"{self.capacity_tets} (capacity = {self.capacity:g} per "
                             "particle); raise capacity")

    def _padded(self, nodes: np.ndarray) -> np.ndarray:
        out = np.zeros((self.capacity_tets, 4), np.int32)
        out[:len(nodes)] = nodes
        return out

    def pair_count(self) -> int:
        return self.capacity_tets if hasattr(self, "capacity_tets") else super().pair_count()

    def before_launch(self, sim, n: int) -> int:
        if sim.step_count >= self.next_rebuild:
            self.rebuild(sim)
            self.next_rebuild = sim.step_count + self.every
        return min(n, self.next_rebuild - sim.step_count)

    def rebuild(self, sim):
        """New Delaunay tetrahedra of the present centres; reference volumes carried."""
        start = time.perf_counter()
        x = sim.x.to_numpy()
        v_old, v0_old = self.v.to_numpy(), self.v0.to_numpy()
        tets = geometry.tetrahedra(dataclasses.replace(sim.system, position=x))
        self._check_capacity(len(tets.nodes))
        total = (None if self.material_volume is None
                 else self.material_volume - hull_shell_volume(x, self.shell))
        v0_new = carried_reference_volumes(v_old, v0_old, tets.node_volume0, total)
        self.tets = dataclasses.replace(tets, node_volume0=v0_new)
        self.nodes.from_numpy(self._padded(tets.nodes))
        self.v0.from_numpy(v0_new)
        self.v.from_numpy(tets.node_volume0)
        self.rebuilds += 1
        self.rebuild_seconds += time.perf_counter() - start

    def record(self, sim) -> dict:
        base = super().record(sim)
        # the reference volumes of the field (the host copy of a restored checkpoint's term
        # is the start's; the field is the checkpoint's)
        base["volume_ratio"] = (self.v.to_numpy() / self.v0.to_numpy(), *base["volume_ratio"][1:])
        return {**base,
                "rebuilds": (np.asarray(self.rebuilds), "1", "rebuilds of the tetrahedra so far"),
                "rebuild_seconds": (np.asarray(self.rebuild_seconds), "s",
                                    "host time of the rebuilds")}

    def describe(self) -> str:
        return (f"flowing_nodal_volume: bulk modulus K = {self.bulk_modulus:g} Pa on "
                f"{self._where()} node volumes, rebuilt every {self.every} steps"
                + (f", holding the hull's parallel body at {self.shell:g} m" if self.shell else ""))
