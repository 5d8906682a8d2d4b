"""The evolving particle state on Taichi fields, and its copies to and from numpy.

N particles: x, x_ref (reference positions), v (N, 3) m, m/s; f (N, 3) N, the bond (and pair)
force sums of the last step; radius (N,) m; inv_mass (N,) 1/kg; group (N,) int. With rotation:
w (N, 3) rad/s, torque (N, 3) N·m, inv_inertia (N,) 1/(kg·m²).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.engine.fields import Uploader


class ParticleState:
    def __init__(self, system, rotation: bool):
        n = system.n_particles
        self.system, self.rotation = system, bool(rotation)
        self.x = ti.Vector.field(3, ti.f64, n)
        self.x_ref = ti.Vector.field(3, ti.f64, n)
        self.v = ti.Vector.field(3, ti.f64, n)
        self.f = ti.Vector.field(3, ti.f64, n)
        self.radius = ti.field(ti.f64, n)
        self.inv_mass = ti.field(ti.f64, n)
        self.group = ti.field(ti.i32, n)
        self.w = self.torque = self.inv_inertia = None
        if rotation:
            self.w = ti.Vector.field(3, ti.f64, n)
            self.torque = ti.Vector.field(3, ti.f64, n)
            self.inv_inertia = ti.field(ti.f64, n)
        # one launch each (Uploader), not a from_numpy kernel per field
        Uploader([self.x_ref, self.radius, self.group]).load(
            [system.position, system.radius, system.group.astype(np.int32)])
        self._masses = Uploader([self.inv_mass] + ([self.inv_inertia] if rotation else []))
        self._reset, self._reset_also = None, None

    def set_masses(self, mass, inertia):
        """Masses (N,) kg and moments of inertia (N,) kg·m²."""
        mass, inertia = np.asarray(mass, float), np.asarray(inertia, float)
        for name, value in (("mass", mass), ("inertia", inertia)):
            if value.shape != (self.system.n_particles,) or not np.all(value > 0):
                raise ValueError(f"{name}: expected {self.system.n_particles} positive values")
        self.mass, self.inertia = mass, inertia
        self._masses.load([1.0 / mass] + ([1.0 / inertia] if self.rotation else []))

    def reset(self, also=()):
        """The reference positions, at rest, no force; the fields ``also`` (e.g. the bond
        histories) set to zero in the same launch."""
        also = tuple(also)
        if self._reset is None or self._reset_also != tuple(map(id, also)):
            self._reset, self._reset_also = self._build_reset(also), tuple(map(id, also))
        self._reset()

    def _build_reset(self, also):
        x, x_ref, v, f, w, torque, rot = (self.x, self.x_ref, self.v, self.f, self.w,
                                          self.torque, self.rotation)
        zero3 = ti.types.vector(3, ti.f64)(0.0, 0.0, 0.0)

        @ti.kernel
        def reset():
            for p in x:
                x[p] = x_ref[p]   # x_ref holds the system's positions, as they were copied
                v[p] = zero3
                f[p] = zero3
                if ti.static(rot):
                    w[p] = zero3
                    torque[p] = zero3
            for k in ti.static(range(len(also))):
                for I in ti.grouped(also[k]):
                    also[k][I] = 0.0

        return reset

    def to_numpy(self) -> dict:
        """Copies: position, velocity, force (N, 3), and with rotation angular_velocity and
        torque (N, 3)."""
        out = {"position": self.x.to_numpy(), "velocity": self.v.to_numpy(),
               "force": self.f.to_numpy()}
        if self.rotation:
            out["angular_velocity"] = self.w.to_numpy()
            out["torque"] = self.torque.to_numpy()
        return out
