"""The evolving particle state on Taichi fields, and its copies to and from numpy.

N particles: x, x_ref (reference positions), v (N, 3) m, m/s; f (N, 3) N, the bond (and pair)
force sums of the last step; radius (N,) m; inv_mass (N,) 1/kg; group (N,) int. With rotation:
w (N, 3) rad/s, torque (N, 3) N·m, inv_inertia (N,) 1/(kg·m²).
"""

from __future__ import annotations

import numpy as np
import taichi as ti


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
        self.x_ref.from_numpy(system.position)
        self.radius.from_numpy(system.radius)
        self.group.from_numpy(system.group.astype(np.int32))

    def set_masses(self, mass, inertia):
        """Masses (N,) kg and moments of inertia (N,) kg·m²."""
        mass, inertia = np.asarray(mass, float), np.asarray(inertia, float)
        for name, value in (("mass", mass), ("inertia", inertia)):
            if value.shape != (self.system.n_particles,) or not np.all(value > 0):
                raise ValueError(f"{name}: expected {self.system.n_particles} positive values")
        self.mass, self.inertia = mass, inertia
        self.inv_mass.from_numpy(1.0 / mass)
        if self.rotation:
            self.inv_inertia.from_numpy(1.0 / inertia)

    def reset(self):
        """The reference positions, at rest, no force."""
        self.x.from_numpy(self.system.position)
        self.v.fill(0.0)
        self.f.fill(0.0)
        if self.rotation:
            self.w.fill(0.0)
            self.torque.fill(0.0)

    def to_numpy(self) -> dict:
        """Copies: position, velocity, force (N, 3), and with rotation angular_velocity and
        torque (N, 3)."""
        out = {"position": self.x.to_numpy(), "velocity": self.v.to_numpy(),
               "force": self.f.to_numpy()}
        if self.rotation:
            out["angular_velocity"] = self.w.to_numpy()
            out["torque"] = self.torque.to_numpy()
        return out
