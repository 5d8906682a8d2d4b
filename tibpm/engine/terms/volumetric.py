"""The volumetric many-body term: a bulk modulus K acting on each particle's dilatation θ, the
pressure it makes carried along the bonds (the formulas, energy and stable time step:
:mod:`tibpm.mechanics.bond_dilatation`).

Each step, after the drift: θ_i = Σ_b c_ib e_b over particle i's bonds (a loop over the bonds,
atomic adds), then each bond's tension T_b = K (V_i θ_i c_ib + V_j θ_j c_jb) along its axis
(a second loop, added atomically to the particles' forces, as a pair-loop term: the builder
then takes the atomic accumulation). The term needs no rotation and keeps no history: it is
elastic, U = Σ ½ K V_i θ_i².
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.mechanics import bond_dilatation as geometry
from tibpm.engine.kinematics import dot
from tibpm.engine.terms.base import LinearStiffnessTerm, particle_sums
from tibpm.laws.params import plain


class Volumetric(LinearStiffnessTerm):
    """bulk_modulus: K (Pa) of the term; volumes: each particle's volume share (N,) m³ (default:
    the box volume in proportion to r³, :func:`tibpm.mechanics.bond_dilatation.particle_volumes`); weights:
    "lps" or "exact" (:func:`tibpm.mechanics.bond_dilatation.neighbourhood`)."""

    name = "volumetric"
    pair_loop = True

    def __init__(self, bulk_modulus: float, volumes=None, weights: str = "lps"):
        k = float(bulk_modulus)
        if not (np.isfinite(k) and k >= 0):
            raise ValueError(f"volumetric bulk_modulus = {plain(bulk_modulus)!r}: expected a "
                             "non-negative number (Pa)")
        self.bulk_modulus, self.volumes, self.weights = k, volumes, weights

    def allocate(self, sim):
        system = sim.system
        self.nbh = geometry.neighbourhood(system, self.volumes, self.weights)
        n, nb = system.n_particles, max(1, system.n_bonds)
        self.theta = ti.field(ti.f64, n)
        self.volume = ti.field(ti.f64, n)
        self.ends = ti.Vector.field(2, ti.i32, nb)
        self.bond = ti.Vector.field(3, ti.f64, nb)  # rest length, c_i, c_j
        self.k = ti.field(ti.f64, ())
        self.volume.from_numpy(self.nbh.volume)
        if system.n_bonds:
            self.ends.from_numpy(np.stack([system.bond_i, system.bond_j], 1).astype(np.int32))
            self.bond.from_numpy(np.stack([system.rest_length, self.nbh.c_i, self.nbh.c_j], 1))
        self.k[None] = self.bulk_modulus

    def pair_count(self) -> int:
        return self.n_bonds

    @property
    def n_bonds(self) -> int:
        return int(self.nbh.c_i.shape[0])

    def _axis(self, sim):
        x, box, space, ends = sim.particles.x, sim.box, sim.space, self.ends

        @ti.func
        def axis(b):
            i, j = ends[b][0], ends[b][1]
            box_v = [box[None][a] for a in ti.static(range(3))]
            d = space.minimum_image([x[j][c] - x[i][c] for c in ti.static(range(3))], box_v)
            dist = ti.sqrt(dot(d, d))
            return i, j, ti.Vector(d), dist

        return axis

    def step_begin(self, sim):
        theta, bond, n, nb = self.theta, self.bond, sim.system.n_particles, self.n_bonds
        axis = self._axis(sim)

        @ti.func
        def add_bond(b):
            i, j, _, dist = axis(b)
            ext = dist - bond[b][0]
            theta[i] += bond[b][1] * ext
            theta[j] += bond[b][2] * ext

        return particle_sums(theta, n, nb, add_bond)

    def pair_force(self, sim):
        theta, bond, volume, k, f = self.theta, self.bond, self.volume, self.k, sim.particles.f
        axis = self._axis(sim)

        @ti.func
        def pressure(b, dt):
            i, j, d, dist = axis(b)
            if dist > 0.0:
                tension = k[None] * (volume[i] * theta[i] * bond[b][1]
                                     + volume[j] * theta[j] * bond[b][2])
                force = (tension / dist) * d
                f[i] += force
                f[j] -= force

        return pressure

    def virial(self, sim) -> np.ndarray:
        """Σ_b T_b n_b ⊗ d_b (3, 3) N·m over the bonds at the last force computation: the
        term's share of the virial stress, (1/V) of it in Pa (V the cell's volume)."""
        if not hasattr(self, "_virial_kernel"):
            theta, bond, volume, k = self.theta, self.bond, self.volume, self.k
            axis, nb = self._axis(sim), self.n_bonds
            out = self._virial = ti.Matrix.field(3, 3, ti.f64, ())

            @ti.kernel
            def virial_kernel():
                out[None] = ti.Matrix.zero(ti.f64, 3, 3)
                for b in range(nb):
                    i, j, d, dist = axis(b)
                    if dist > 0.0:
                        tension = k[None] * (volume[i] * theta[i] * bond[b][1]
                                             + volume[j] * theta[j] * bond[b][2])
                        out[None] += (tension / dist) * d.outer_product(d)

            self._virial_kernel = virial_kernel
        self._virial_kernel()
        return self._virial.to_numpy()

    def linear_restoring(self, system):
        """u (N, 3) m -> f (N, 3) N: the term's linearised force on ``system`` at rest (numpy;
        the operator of the static oracle and the stable step), on the allocated neighbourhood
        or, before allocation, on ``system``'s own."""
        nbh = (self.nbh if hasattr(self, "nbh")
               else geometry.neighbourhood(system, self.volumes, self.weights))
        return geometry.linear_restoring(system, nbh, self.bulk_modulus)

    def record(self, sim) -> dict:
        return {"dilatation": (self.theta.to_numpy(), "1",
                               "particle dilatation θ of the volumetric term")}

    def describe(self) -> str:
        return f"volumetric: bulk modulus K = {self.bulk_modulus:g} Pa on the bonded dilatation"
