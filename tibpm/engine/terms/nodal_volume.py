"""The nodal-volume term: a bulk modulus K on each particle's share of a tessellation's volume,
conserving the sample's volume (formulas, energy, stable step and why not the bonds:
:mod:`tibpm.mechanics.node_volumes`).

Each step, after the drift: the tetrahedra's volumes V_t from the present corners (node 0 as
it is, the others at their image nearest to it), a quarter of each added atomically to its
four nodes (v_i); then for each tetrahedron p̄_t = K (mean over its nodes of v_i/v0_i − 1) and
the force −p̄_t ∂V_t/∂x_a on each corner, added atomically (a pair-loop term over the
tetrahedra: the builder takes the atomic-add path). Elastic, no history, no rotation.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.mechanics import node_volumes as geometry
from tibpm.engine.terms.base import LinearStiffnessTerm, particle_sums
from tibpm.laws.params import plain


class NodalVolume(LinearStiffnessTerm):
    """bulk_modulus: K (Pa) of the term."""

    name = "nodal_volume"
    pair_loop = True

    def __init__(self, bulk_modulus: float):
        k = float(bulk_modulus)
        if not (np.isfinite(k) and k >= 0):
            raise ValueError(f"nodal_volume bulk_modulus = {plain(bulk_modulus)!r}: expected a "
                             "non-negative number (Pa)")
        self.bulk_modulus = k

    def allocate(self, sim):
        system = sim.system
        self.tets = geometry.tetrahedra(system)
        n, t = system.n_particles, len(self.tets.nodes)
        self.nodes = ti.Vector.field(4, ti.i32, max(1, t))
        self.v0 = ti.field(ti.f64, n)
        self.v = ti.field(ti.f64, n)
        self.k = ti.field(ti.f64, ())
        self.sums = ti.field(ti.f64, ())
        if t:
            self.nodes.from_numpy(self.tets.nodes)
        self.v0.from_numpy(self.tets.node_volume0)
        self.k[None] = self.bulk_modulus

    def pair_count(self) -> int:
        return int(len(self.tets.nodes))

    def _corners(self, sim):
        x, box, space, nodes = sim.particles.x, sim.box, sim.space, self.nodes

        @ti.func
        def corners(t):
            # volume and ∂V/∂x of corners 1, 2, 3 (corner 0 takes minus their sum)
            box_v = [box[None][a] for a in ti.static(range(3))]
            a = nodes[t][0]
            e = [ti.Vector(space.minimum_image([x[nodes[t][m]][c] - x[a][c]
                                                for c in ti.static(range(3))], box_v))
                 for m in ti.static(range(1, 4))]
            g1, g2, g3 = e[1].cross(e[2]) / 6.0, e[2].cross(e[0]) / 6.0, e[0].cross(e[1]) / 6.0
            return e[0].dot(g1), g1, g2, g3

        return corners

    def step_begin(self, sim):
        v, nodes, n, t_count = self.v, self.nodes, sim.system.n_particles, self.pair_count()
        corners = self._corners(sim)

        @ti.func
        def add_tetrahedron(t):
            vol, _, _, _ = corners(t)
            for m in ti.static(range(4)):
                v[nodes[t][m]] += 0.25 * vol

        return particle_sums(v, n, t_count, add_tetrahedron)

    def _pressure(self):
        v, v0, k, nodes = self.v, self.v0, self.k, self.nodes

        @ti.func
        def mean_pressure(t):
            s = 0.0
            for m in ti.static(range(4)):
                s += v[nodes[t][m]] / v0[nodes[t][m]] - 1.0
            return 0.25 * k[None] * s

        return mean_pressure

    def pair_force(self, sim):
        f, nodes = sim.particles.f, self.nodes
        corners, mean_pressure = self._corners(sim), self._pressure()

        @ti.func
        def pressure(t, dt):
            _, g1, g2, g3 = corners(t)
            p = mean_pressure(t)
            f[nodes[t][0]] += p * (g1 + g2 + g3)
            f[nodes[t][1]] -= p * g1
            f[nodes[t][2]] -= p * g2
            f[nodes[t][3]] -= p * g3

        return pressure

    def virial(self, sim) -> np.ndarray:
        """(3, 3) N·m: −Σ_a x_a ⊗ f_a over the term's forces at the last force computation,
        = Σ_t p̄_t V_t I; over the cell volume, the term's share of the stress (Pa)."""
        if not hasattr(self, "_virial_kernel"):
            corners, mean_pressure, sums, t_count = (self._corners(sim), self._pressure(),
                                                      self.sums, self.pair_count())

            @ti.kernel
            def virial_kernel():
                sums[None] = 0.0
                for t in range(t_count):
                    vol, _, _, _ = corners(t)
                    sums[None] += mean_pressure(t) * vol

            self._virial_kernel = virial_kernel
        self._virial_kernel()
        return float(self.sums[None]) * np.eye(3)

    def linear_restoring(self, system):
        """u (N, 3) m -> f (N, 3) N: the term's linearised force on ``system`` at rest (numpy;
        the operator of the static oracle and the stable step), on the allocated tessellation
        or, before allocation, on ``system``'s own."""
        tets = self.tets if hasattr(self, "tets") else geometry.tetrahedra(system)
        return geometry.linear_restoring(system, tets, self.bulk_modulus)

    def record(self, sim) -> dict:
        return {"volume_ratio": (self.v.to_numpy() / self.tets.node_volume0, "1",
                                 "node volume ratio J of the nodal-volume term")}

    def _where(self) -> str:
        return (f"{self.pair_count()} tetrahedra's" if hasattr(self, "tets")
                else "the Delaunay tetrahedra's")

    def describe(self) -> str:
        return (f"nodal_volume: bulk modulus K = {self.bulk_modulus:g} Pa on {self._where()} "
                "node volumes")
