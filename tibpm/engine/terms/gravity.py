"""Gravity: the weight m g on every free particle.

Mass scaling (masses times S for a larger stable Δt, physical time kept) must not scale the
weight: this term applies the *real* weight m_real g = (m/S) g, so static loads (a column's
settlement ρgH²/(2M), a plate's hydrostatic pressure) are right; the free-fall acceleration of
a particle is then g/S, as every inertial effect is scaled by S. Pass ``mass_scale = S``.
It sets no limit on Δt (a constant force does not change the step map's eigenvalues).
"""


import numpy as np
import taichi as ti

from tibpm.engine.terms.base import ForceTerm
from tibpm.laws.params import plain


class Gravity(ForceTerm):
    name = "gravity"

    def __init__(self, g=(0.0, 0.0, -9.81), mass_scale: float = 1.0):
        g = np.asarray(g, float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity g = {plain(g)!r}: expected 3 finite numbers (m/s²)")
        if not (np.isfinite(mass_scale) and mass_scale > 0):
            raise ValueError(f"gravity mass_scale = {plain(mass_scale)!r}: expected a positive "
                             "number")
        self.g, self.mass_scale = g, float(mass_scale)

    def allocate(self, sim):
        self.g_field = ti.Vector.field(3, ti.f64, ())
        self.g_field[None] = (self.g / self.mass_scale).tolist()

    def particle_force(self, sim):
        inv_mass, g = sim.particles.inv_mass, self.g_field

        @ti.func
        def weight(p):
            return g[None] / inv_mass[p], ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)

        return weight

    def describe(self) -> str:
        s = f"gravity g = ({', '.join(f'{c:g}' for c in self.g)}) m/s²"
        return s + (f", real weight under mass scaling ×{self.mass_scale:g}"
                    if self.mass_scale != 1.0 else "")
