"""Prescribed motion of particle groups (plates, driven layers): the integrator's method for
the particles that follow their group's :class:`~tibpm.engine.motion.Motion` instead of the
forces (:func:`tibpm.engine.integrator.build_particle_updates` moves them; it adds no force).

A prescribed particle is placed on its path (m) at the end of each step, its velocity (m/s) the
mean velocity of the step; the bond forces on it are still summed (the group force is minus the
force its drive exerts on the sample). Free particles ignore it.
"""


import taichi as ti

from tibpm.engine.motion import MotionFields


class PrescribedMotion:
    """motions: ``{group: Motion}`` for groups 1..n_groups − 1."""

    def __init__(self, motions: dict, n_groups: int):
        self.motions = dict(motions)
        self.n_groups = int(n_groups)
        self.tables = any(m.has_table for m in self.motions.values())
        self.turning = any(m.turns for m in self.motions.values())

    def allocate(self):
        self.store = MotionFields(self.n_groups, self.tables, self.turning).allocate()
        for group, motion in self.motions.items():
            self.set(group, motion)

    def set(self, group: int, motion):
        if not 0 < group < self.n_groups:
            raise ValueError(f"group {group}: prescribed groups are 1..{self.n_groups - 1}")
        self.motions[group] = motion
        self.store.write(group, motion)

    def build(self, sim):
        """Taichi functions: prescribed(p) -> 0/1, position(p, t) -> (3,) m, and
        spin(p) -> (3,) rad/s (the group's Ω)."""
        f = self.store.fields
        group = sim.particles.group
        prescribed_flag = f["prescribed"]
        displacement = self.store.displacement_func()

        x_ref, turning = sim.particles.x_ref, self.turning
        spin_f, center_f = (f["spin"], f["center"]) if turning else (None, None)

        @ti.func
        def position(p, t):
            gi = group[p]
            x = x_ref[p]
            if ti.static(turning):
                om = spin_f[gi]
                rate = om.norm()
                if rate > 0.0:
                    k = om / rate
                    r = x - center_f[gi]
                    c, s = ti.cos(rate * t), ti.sin(rate * t)
                    x = center_f[gi] + c * r + s * k.cross(r) + (1.0 - c) * k.dot(r) * k
            return x + displacement(gi, t)

        @ti.func
        def spin(p):
            om = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
            if ti.static(turning):
                om = spin_f[group[p]]
            return om

        @ti.func
        def prescribed(p):
            return prescribed_flag[group[p]]

        self.position, self.spin, self.prescribed = position, spin, prescribed
