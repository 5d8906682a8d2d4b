"""Walls: rigid surfaces that touch the particles with the contact law
(:mod:`tibpm.engine.contact_law`), each with its own material and motion.

Shapes (``Wall.kind``, geometry in :mod:`tibpm.engine.wall_shapes`): "plane" (infinite; the
particles on the side ``normal`` points to), "cylinder_inside" (particles inside a cylinder of
``radius`` about the axis through ``point`` along ``normal``), "cylinder_outside" (particles
outside it), and the two-sided thin plates "disc" (centre ``point``, ``normal``, ``radius``),
"rectangle" (centre ``point``, ``normal``, side lengths ``size`` along ``edge`` and along
normal × edge) and "mesh" (``triangles`` (T, 3, 3) m, e.g. from an STL file:
:meth:`Wall.from_stl`; ``point`` its reference point for the motion and the torque). A wall
translates by its :class:`~tibpm.engine.motion.Motion` d(t) (sine, velocity, piecewise tables;
no turning), its velocity the step's mean (d(t) − d(t − Δt))/Δt. A particle–wall contact has
R* = r, m* = m, the lever arm a = r − δ/2; its tangential history lives per (particle,
element) while it lasts (a mesh has an element per triangle). Recorded each step: the force
on every wall (minus the sum of its contact forces) and the torque of those forces about the
wall's present ``point``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import taichi as ti

from tibpm.engine.contact_law import (ContactMaterial, RollingResistance, build_contact_response,
                           contact_omega, history_width, pair_constants)
from tibpm.engine.fields import FieldGroup
from tibpm.engine.motion import Motion, MotionFields
from tibpm.engine.wall_shapes import TRIANGLE, element_contact, triangle_normals, wall_elements
from tibpm.engine.terms.base import ForceTerm
from tibpm.laws.params import plain

vec = ti.types.vector(3, ti.f64)
KINDS = ("plane", "cylinder_inside", "cylinder_outside", "disc", "rectangle", "mesh")
#: the most (particle, element) history slots the walls may hold (3 f64 each)
MAX_SLOTS = 30_000_000


@dataclass(frozen=True)
class Wall:
    """kind: one of KINDS; point (3,) m; normal (3,): the plane's, disc's or rectangle's
    normal or the cylinder's axis (normalised here); radius (m): the cylinder's or disc's;
    size (2,) m: the rectangle's side lengths along ``edge`` (3,) (made normal to ``normal``)
    and along normal × edge; triangles (T, 3, 3) m: a mesh's triangles; material: its contact
    constants; motion: its translation (None: fixed)."""

    kind: str = "plane"
    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)
    radius: float = 0.0
    material: ContactMaterial = field(default_factory=ContactMaterial)
    motion: Motion | None = None
    size: tuple = (0.0, 0.0)
    edge: tuple = (1.0, 0.0, 0.0)
    triangles: np.ndarray | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_stl(cls, path, scale: float = 1.0, offset=(0.0, 0.0, 0.0), **kw) -> "Wall":
        """A mesh wall of the triangles of the STL file ``path`` (ASCII or binary), each
        vertex times ``scale`` (the file's unit in m) plus ``offset`` (m); ``kw``: the other
        fields (point, material, motion)."""
        from tibpm.sample.stl_mesh import read_stl

        triangles = read_stl(path) * float(scale) + np.asarray(offset, float)
        return cls(kind="mesh", triangles=triangles, **kw)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"wall kind = {self.kind!r}: expected one of {', '.join(KINDS)}")
        normal = np.asarray(self.normal, float)
        if normal.shape != (3,) or not np.linalg.norm(normal) > 0:
            raise ValueError(f"wall normal = {plain(self.normal)!r}: expected a non-zero 3-vector")
        if self.kind in ("cylinder_inside", "cylinder_outside", "disc") and not self.radius > 0:
            raise ValueError(f"wall radius = {plain(self.radius)!r}: a {self.kind} needs a "
                             "radius > 0 m")
        if self.kind == "rectangle":
            size, edge = np.asarray(self.size, float), np.asarray(self.edge, float)
            if size.shape != (2,) or not np.all(size > 0):
                raise ValueError(f"wall size = {plain(self.size)!r}: a rectangle needs two side "
                                 "lengths > 0 m")
            if edge.shape != (3,) or not (np.linalg.norm(np.cross(edge, normal))
                                          > 1e-9 * np.linalg.norm(edge)):
                raise ValueError(f"wall edge = {plain(self.edge)!r}: expected a 3-vector not "
                                 "parallel "
                                 f"to the normal {plain(self.normal)!r}")
        if self.kind == "mesh":
            tri = np.asarray(self.triangles if self.triangles is not None else [], float)
            if tri.ndim != 3 or tri.shape[1:] != (3, 3) or not len(tri):
                raise ValueError(f"wall triangles: shape {tri.shape}, a mesh needs (T, 3, 3) m "
                                 "with T ≥ 1")
            if not np.all(np.isfinite(tri)):
                raise ValueError("wall triangles: non-finite vertex coordinates")
            triangle_normals(tri)
            object.__setattr__(self, "triangles", tri)
        if self.motion is not None and self.motion.turns:
            raise ValueError("a wall translates only: its motion may not spin")
        object.__setattr__(self, "normal", tuple(normal / np.linalg.norm(normal)))


class Walls(ForceTerm):
    """The walls of a simulation. material: the particles' contact constants; model: "hertz"
    or "linear"; tangential: friction and its history; max_overlap: the overlap (a fraction of
    the radius) at which the contact stiffness sets the stable Δt; rolling: a
    :class:`RollingResistance` of the particle–wall contacts (None: none)."""

    name = "walls"
    pair_loop = True

    def __init__(self, walls, material: ContactMaterial | None = None, model: str = "hertz",
                 tangential: bool = True, max_overlap: float = 0.01,
                 rolling: RollingResistance | None = None):
        self.walls = list(walls)
        if not self.walls:
            raise ValueError("Walls: give at least one Wall")
        self.material = material or ContactMaterial()
        self.model, self.tangential = model, bool(tangential)
        self.rolling = rolling
        self.needs_rotation = self.tangential or rolling is not None
        self.constants = [pair_constants(self.material, w.material, model) for w in self.walls]
        self.width = history_width(rolling)
        self.max_overlap = float(max_overlap)
        self.tables = any(w.motion is not None and w.motion.has_table for w in self.walls)

    def allocate(self, sim):
        n_w, n = len(self.walls), sim.system.n_particles
        elements = [(k, e) for k, wall in enumerate(self.walls) for e in wall_elements(wall)]
        self.n_elements = n_e = len(elements)
        if n * n_e > MAX_SLOTS:
            raise ValueError(f"walls: {n} particles × {n_e} wall elements (triangles) = "
                             f"{n * n_e} history slots, more than {MAX_SLOTS}: use a coarser "
                             "mesh or planes and cylinders")
        group = FieldGroup()
        self.kind = group.field(ti.i32, n_e)
        self.owner = group.field(ti.i32, n_e)  # the element's wall
        self.origin = group.field(ti.f64, n_e, 3)  # relative to the wall's point, m
        self.axis = group.field(ti.f64, n_e, 3)
        self.edge_u = group.field(ti.f64, n_e, 3)
        self.edge_w = group.field(ti.f64, n_e, 3)
        self.radius = group.field(ti.f64, n_e)
        self.first = group.field(ti.i32, n_w)  # each wall's first element and their count
        self.count = group.field(ti.i32, n_w)
        self.point0 = group.field(ti.f64, n_w, 3)
        self.c = group.field(ti.f64, (n_w, 9))
        self.at = group.field(ti.f64, n_w, 3)  # present point, m
        self.velocity = group.field(ti.f64, n_w, 3)
        self.force = group.field(ti.f64, n_w, 3)
        self.torque = group.field(ti.f64, n_w, 3)
        self.hist = group.field(ti.f64, (n, n_e), self.width)
        group.finalize()
        self.store = MotionFields(n_w, self.tables).allocate()
        for e, (k, (code, origin, a, u, w, radius)) in enumerate(elements):
            self.kind[e], self.owner[e], self.radius[e] = code, k, radius
            for fld, value in ((self.origin, origin), (self.axis, a), (self.edge_u, u),
                               (self.edge_w, w)):
                fld[e] = [float(c) for c in value]
        owners = np.array([k for k, _ in elements])
        for k, wall in enumerate(self.walls):
            self.first[k] = int(np.searchsorted(owners, k))
            self.count[k] = int(np.sum(owners == k))
            self.point0[k] = list(map(float, wall.point))
            self.store.write(k, wall.motion or Motion())
        rolling = self.rolling.constants() if self.rolling else [0.0] * 3
        self.c.from_numpy(np.asarray([c + rolling for c in self.constants], float))
        self.motions = [w.motion or Motion() for w in self.walls]

    def set_motion(self, sim, k: int, motion: Motion, continuous: bool = True):
        """Wall k follows ``motion`` from now on (``continuous``: from where it is)."""
        if continuous:
            motion = motion.rebased(self.motions[k], sim.time)
        self.motions[k] = motion
        self.store.write(k, motion)

    def step_begin(self, sim):
        n_w = len(self.walls)
        place = self.store.placement_func(self.point0, self.at, self.velocity)
        force, torque = self.force, self.torque

        @ti.func
        def begin(t_new, dt):
            for k in range(n_w):
                place(k, t_new, dt)
                force[k] = vec(0.0, 0.0, 0.0)
                torque[k] = vec(0.0, 0.0, 0.0)

        return begin

    def pair_count(self) -> int:
        return self.hist.shape[0] * self.n_elements

    def pair_force(self, sim):
        state, n_e = sim.particles, self.n_elements
        x, v, w, f, torque_p = state.x, state.v, state.w, state.f, state.torque
        radius, inv_mass, rot, tangential = state.radius, state.inv_mass, state.rotation, self.tangential
        kind, owner, origin, axis, edge_u, edge_w, el_r = (self.kind, self.owner, self.origin,
                                                           self.axis, self.edge_u, self.edge_w,
                                                           self.radius)
        first, count, c_field, hist = self.first, self.count, self.c, self.hist
        at, velocity, force_w, torque_w = self.at, self.velocity, self.force, self.torque
        respond = build_contact_response(self.model, tangential, self.rolling)
        rolls, width = self.rolling is not None, self.width
        meshes = any(wall.kind == "mesh" for wall in self.walls)

        @ti.func
        def surface(p, e):
            k = owner[e]
            return element_contact(kind[e], x[p], at[k] + origin[e], axis[e], edge_u[e],
                                   edge_w[e], el_r[e])

        @ti.func
        def shadowed(p, e, q, face):
            # a mesh triangle's contact at q that another triangle of the mesh holds: a face
            # contact at the same point of an earlier triangle; for an edge or vertex contact
            # also q in the plane of a face contact, or an earlier edge contact at q
            k, r, hidden = owner[e], radius[p], False
            tol = 1e-6 * r
            for o in range(first[k], first[k] + count[k]):
                if o != e:
                    dist_o, _, q_o, face_o = surface(p, o)
                    if dist_o < r:
                        same = o < e and (q_o - q).norm() < tol
                        if face_o == 1:
                            if same or (face == 0 and ti.abs((q - at[k] - origin[o]).dot(
                                    axis[o])) < tol):
                                hidden = True
                        elif face == 0 and same:
                            hidden = True
            return hidden

        @ti.func
        def pair(pe, dt):
            p, e = pe // n_e, pe % n_e
            k = owner[e]
            dist, n, q, face = surface(p, e)
            delta = radius[p] - dist
            touching = delta > 0.0 and dist > -radius[p]
            if ti.static(meshes):
                if touching and kind[e] == TRIANGLE:
                    touching = not shadowed(p, e, q, face)
            if touching:
                a_p = radius[p] - 0.5 * delta
                v_rel = v[p] - velocity[k]
                if ti.static(rot):
                    v_rel -= a_p * w[p].cross(n)
                c = ti.Vector([c_field[k, s] for s in ti.static(range(6))], dt=ti.f64)
                cr = ti.Vector([c_field[k, 6 + s] for s in ti.static(range(3))], dt=ti.f64)
                w_rel = vec(0.0, 0.0, 0.0)
                if ti.static(rolls):
                    w_rel = w[p]
                force, roll, h = respond(c, cr, delta, n, v_rel, w_rel, radius[p],
                                         1.0 / inv_mass[p], hist[p, e], dt)
                hist[p, e] = h
                f[p] += force
                force_w[k] -= force
                torque_w[k] -= (x[p] - a_p * n - at[k]).cross(force)
                if ti.static(tangential and rot):
                    torque_p[p] += -a_p * n.cross(force - force.dot(n) * n)
                if ti.static(rolls):
                    torque_p[p] += roll
                    torque_w[k] -= roll
            else:
                hist[p, e] = ti.Vector([0.0] * width, dt=ti.f64)

        return pair

    def reset(self, sim):
        self.hist.fill(0.0)
        self.force.fill(0.0)
        self.torque.fill(0.0)

    def stable_dt(self, sim) -> float:
        """2/ω of the lightest particle on the stiffest wall at ``max_overlap`` of its radius."""
        p = int(np.argmin(sim.mass))
        r, m = float(sim.system.radius[p]), float(sim.mass[p])
        return min(2.0 / contact_omega(c, self.model, r, m, self.max_overlap * r, self.rolling)
                   for c in self.constants)

    def record(self, sim) -> dict:
        return {"wall_force": (self.force.to_numpy(), "N", "force on each wall (W, 3)"),
                "wall_torque": (self.torque.to_numpy(), "N m",
                                "torque on each wall about its point (W, 3)")}

    def describe(self) -> str:
        parts = [f"{w.kind}{f' of {len(w.triangles)} triangles' if w.kind == 'mesh' else ''} "
                 f"at {tuple(float(c) for c in w.point)}" for w in self.walls]
        kind = "Hertz–Mindlin" if self.model == "hertz" else "linear spring–dashpot"
        roll = f", rolling resistance μ_r = {self.rolling.friction:g}" if self.rolling else ""
        return f"walls ({kind}{roll}): " + "; ".join(parts)
