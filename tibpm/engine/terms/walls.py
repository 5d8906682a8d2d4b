"""Walls: rigid surfaces that touch the particles with the contact law
(:mod:`tibpm.engine.contact_law`), each with its own material and motion.

Shapes (``Wall.kind``): "plane" (infinite; the particles on the side ``normal`` points to),
"cylinder_inside" (particles inside a cylinder of ``radius`` about the axis through ``point``
along ``normal``), "cylinder_outside" (particles outside it). A wall translates by its
:class:`~tibpm.engine.motion.Motion` d(t) (sine, velocity, piecewise tables; no turning), its
velocity the step's mean (d(t) − d(t − Δt))/Δt. A particle–wall contact has R* = r, m* = m,
the lever arm a = r − δ/2; its tangential history lives per (particle, wall) while it lasts.
Recorded each step: the force on every wall (minus the sum of its contact forces) and the
torque of those forces about the wall's present ``point``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import taichi as ti

from ..contact_law import ContactMaterial, build_contact_force, contact_omega, pair_constants
from ..fields import FieldGroup
from ..motion import Motion, MotionFields
from .base import ForceTerm

vec = ti.types.vector(3, ti.f64)
KINDS = ("plane", "cylinder_inside", "cylinder_outside")


@dataclass(frozen=True)
class Wall:
    """kind: one of KINDS; point (3,) m; normal (3,): the plane's normal or the cylinder's axis
    (normalised here); radius (m): the cylinder's; material: its contact constants; motion: its
    translation (None: fixed)."""

    kind: str = "plane"
    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    radius: float = 0.0
    material: ContactMaterial = field(default_factory=ContactMaterial)
    motion: Motion | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"wall kind = {self.kind!r}: expected one of {', '.join(KINDS)}")
        normal = np.asarray(self.normal, float)
        if normal.shape != (3,) or not np.linalg.norm(normal) > 0:
            raise ValueError(f"wall normal = {self.normal!r}: expected a non-zero 3-vector")
        if self.kind != "plane" and not self.radius > 0:
            raise ValueError(f"wall radius = {self.radius!r}: a cylinder needs a radius > 0 m")
        if self.motion is not None and self.motion.turns:
            raise ValueError("a wall translates only: its motion may not spin")
        object.__setattr__(self, "normal", tuple(normal / np.linalg.norm(normal)))


class Walls(ForceTerm):
    """The walls of a simulation. material: the particles' contact constants; model: "hertz"
    or "linear"; tangential: friction and its history; max_overlap: the overlap (a fraction of
    the radius) at which the contact stiffness sets the stable Δt."""

    name = "walls"
    pair_loop = True

    def __init__(self, walls, material: ContactMaterial | None = None, model: str = "hertz",
                 tangential: bool = True, max_overlap: float = 0.01):
        self.walls = list(walls)
        if not self.walls:
            raise ValueError("Walls: give at least one Wall")
        self.material = material or ContactMaterial()
        self.model, self.tangential = model, bool(tangential)
        self.needs_rotation = self.tangential
        self.constants = [pair_constants(self.material, w.material, model) for w in self.walls]
        self.max_overlap = float(max_overlap)
        self.tables = any(w.motion is not None and w.motion.has_table for w in self.walls)

    def allocate(self, sim):
        n_w, n = len(self.walls), sim.system.n_particles
        group = FieldGroup()
        self.kind = group.field(ti.i32, n_w)
        self.point0 = group.field(ti.f64, n_w, 3)
        self.axis = group.field(ti.f64, n_w, 3)
        self.radius = group.field(ti.f64, n_w)
        self.c = group.field(ti.f64, (n_w, 6))
        self.at = group.field(ti.f64, n_w, 3)  # present point, m
        self.velocity = group.field(ti.f64, n_w, 3)
        self.force = group.field(ti.f64, n_w, 3)
        self.torque = group.field(ti.f64, n_w, 3)
        self.hist = group.field(ti.f64, (n, n_w), 3)
        group.finalize()
        self.store = MotionFields(n_w, self.tables).allocate()
        for k, wall in enumerate(self.walls):
            self.kind[k] = KINDS.index(wall.kind)
            self.point0[k] = list(map(float, wall.point))
            self.axis[k] = list(wall.normal)
            self.radius[k] = float(wall.radius)
            self.store.write(k, wall.motion or Motion())
        self.c.from_numpy(np.asarray(self.constants, float))
        self.motions = [w.motion or Motion() for w in self.walls]

    def set_motion(self, sim, k: int, motion: Motion, continuous: bool = True):
        """Wall k follows ``motion`` from now on (``continuous``: from where it is)."""
        if continuous:
            motion = motion.rebased(self.motions[k], sim.time)
        self.motions[k] = motion
        self.store.write(k, motion)

    def step_begin(self, sim):
        n_w, displacement = len(self.walls), self.store.displacement_func()
        at, velocity, point0, force, torque = (self.at, self.velocity, self.point0, self.force,
                                               self.torque)

        @ti.func
        def begin(t_new, dt):
            for k in range(n_w):
                d_new = displacement(k, t_new)
                at[k] = point0[k] + d_new
                velocity[k] = (d_new - displacement(k, t_new - dt)) / dt
                force[k] = vec(0.0, 0.0, 0.0)
                torque[k] = vec(0.0, 0.0, 0.0)

        return begin

    def pair_count(self) -> int:
        return self.hist.shape[0] * len(self.walls)

    def pair_force(self, sim):
        state, n_w = sim.particles, len(self.walls)
        x, v, w, f, torque_p = state.x, state.v, state.w, state.f, state.torque
        radius, inv_mass, rot, tangential = state.radius, state.inv_mass, state.rotation, self.tangential
        kind, axis, wall_r, c_field, hist = self.kind, self.axis, self.radius, self.c, self.hist
        at, velocity, force_w, torque_w = self.at, self.velocity, self.force, self.torque
        contact = build_contact_force(self.model, tangential)

        @ti.func
        def surface(p, k):
            # (distance of p's centre from the surface m, unit normal toward p)
            r = x[p] - at[k]
            n = axis[k]
            dist = r.dot(n)
            if kind[k] != 0:
                perp = r - r.dot(axis[k]) * axis[k]
                rho = perp.norm()
                n = perp / ti.max(rho, 1e-300)
                dist = rho - wall_r[k]
                if kind[k] == 1:
                    n, dist = -n, wall_r[k] - rho
            return dist, n

        @ti.func
        def pair(e, dt):
            p, k = e // n_w, e % n_w
            dist, n = surface(p, k)
            delta = radius[p] - dist
            if delta > 0.0 and dist > -radius[p]:
                a_p = radius[p] - 0.5 * delta
                v_rel = v[p] - velocity[k]
                if ti.static(rot):
                    v_rel -= a_p * w[p].cross(n)
                c = ti.Vector([c_field[k, q] for q in ti.static(range(6))], dt=ti.f64)
                force, xi = contact(c, delta, n, v_rel, radius[p], 1.0 / inv_mass[p],
                                    hist[p, k], dt)
                hist[p, k] = xi
                f[p] += force
                force_w[k] -= force
                torque_w[k] -= (x[p] - a_p * n - at[k]).cross(force)
                if ti.static(tangential and rot):
                    torque_p[p] += -a_p * n.cross(force - force.dot(n) * n)
            else:
                hist[p, k] = vec(0.0, 0.0, 0.0)

        return pair

    def reset(self, sim):
        self.hist.fill(0.0)
        self.force.fill(0.0)
        self.torque.fill(0.0)

    def stable_dt(self, sim) -> float:
        """2/ω of the lightest particle on the stiffest wall at ``max_overlap`` of its radius."""
        p = int(np.argmin(sim.mass))
        r, m = float(sim.system.radius[p]), float(sim.mass[p])
        return min(2.0 / contact_omega(c, self.model, r, m, self.max_overlap * r)
                   for c in self.constants)

    def record(self, sim) -> dict:
        return {"wall_force": (self.force.to_numpy(), "N", "force on each wall (W, 3)"),
                "wall_torque": (self.torque.to_numpy(), "N m",
                                "torque on each wall about its point (W, 3)")}

    def describe(self) -> str:
        parts = [f"{w.kind} at {tuple(float(c) for c in w.point)}" for w in self.walls]
        kind = "Hertz–Mindlin" if self.model == "hertz" else "linear spring–dashpot"
        return f"walls ({kind}): " + "; ".join(parts)
