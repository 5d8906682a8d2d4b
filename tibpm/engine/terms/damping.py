"""Local non-viscous damping for a settling stage (PFC, Yade ``NewtonIntegrator damping``):
every free particle's force and torque, component by component, lose α times their own size
against the direction of motion, F_c ← F_c − α |F_c| sign(v_c) (likewise T with ω). It
removes kinetic energy without a viscosity, so a settled state is the static one; it is not a
physical damping, so it is off unless a scene lists it, and ``describe`` reports it."""

import taichi as ti

from tibpm.engine.terms.base import ForceTerm
from tibpm.laws.params import plain


class LocalDamping(ForceTerm):
    name = "local damping"

    def __init__(self, alpha: float = 0.7):
        if not (0.0 <= alpha < 1.0):
            raise ValueError(f"local damping alpha = {plain(alpha)!r}: expected 0 <= alpha < 1")
        self.alpha = float(alpha)

    def force_filter(self, sim):
        alpha, v, w, rot = self.alpha, sim.particles.v, sim.particles.w, sim.particles.rotation

        @ti.func
        def damped(p, force, torque):
            f_out, t_out = force, torque
            for c in ti.static(range(3)):
                f_out[c] -= alpha * ti.abs(force[c]) * ti.math.sign(v[p][c])
                if ti.static(rot):
                    t_out[c] -= alpha * ti.abs(torque[c]) * ti.math.sign(w[p][c])
            return f_out, t_out

        return damped

    def describe(self) -> str:
        return f"local non-viscous damping α = {self.alpha:g} (settling only: not physical)"
