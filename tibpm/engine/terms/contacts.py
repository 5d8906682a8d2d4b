"""Particle–particle contact: the contact law (:mod:`tibpm.engine.contact_law`) between
touching spheres that are not bonded (or whose bond broke), found by the Verlet neighbour
list (:mod:`tibpm.engine.neighbour_list`).

Pair i < j, n = (x_i − x_j)/|x_i − x_j|, overlap δ = r_i + r_j − |x_i − x_j|, lever arms
a = r − δ/2 to the contact point; the contact-point velocity of i relative to j is
v_i − v_j − (a_i ω_i + a_j ω_j) × n. The force F on i (−F on j), torques −a_i n × F_t on i and
−a_j n × F_t on j. The tangential history ξ of the pair lives in its neighbour slot while the
contact lasts and is zeroed when the pair separates (δ ≤ 0).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.engine.contact_law import (ContactMaterial, RollingResistance, build_contact_response,
                           contact_omega, history_width, pair_constants)
from tibpm.engine.neighbour_list import NeighbourList
from tibpm.engine.terms.base import ForceTerm
from tibpm.laws.params import plain

vec = ti.types.vector(3, ti.f64)


class Contacts(ForceTerm):
    """material: the particles' :class:`ContactMaterial`; model: "hertz" (Hertz–Mindlin) or
    "linear" (spring–dashpot); tangential: the tangential force and its history (else
    frictionless, normal only); skin (m): Verlet skin (default a fifth of the largest radius);
    max_partners: neighbour slots per particle; exclude_bonded: bonded pairs feel no contact
    (unless their bond broke); max_overlap: the overlap (a fraction of the smaller radius in a
    pair) at which the Hertz stiffness sets the stable Δt; max_steps: steps per launch at most
    between neighbour-list checks; rolling: a :class:`RollingResistance` (None: none); reach:
    the pair touches at reach × (r_i + r_j), as spheres of reach × their radii (1: their
    surfaces; below 1 a core, for pairs that should only be kept from passing through)."""

    name = "contacts"
    pair_loop = True

    def __init__(self, material: ContactMaterial | None = None, model: str = "hertz",
                 tangential: bool = True, skin: float | None = None, max_partners: int = 24,
                 exclude_bonded: bool = True, max_overlap: float = 0.01, max_steps: int = 200,
                 rolling: RollingResistance | None = None, reach: float = 1.0):
        self.material = material or ContactMaterial()
        self.model = model
        self.constants = pair_constants(self.material, self.material, model)
        self.tangential = bool(tangential)
        self.rolling = rolling
        self.needs_rotation = self.tangential or rolling is not None
        self.skin, self.max_partners = skin, int(max_partners)
        self.exclude_bonded, self.max_steps = bool(exclude_bonded), int(max_steps)
        if not (0 < max_overlap < 1):
            raise ValueError(f"contacts max_overlap = {plain(max_overlap)!r}: expected a "
                             "fraction of "
                             "the radius in (0, 1)")
        self.max_overlap = float(max_overlap)
        if not (0 < reach <= 1):
            raise ValueError(f"contacts reach = {reach!r}: expected a fraction in (0, 1]")
        self.reach = float(reach)

    def allocate(self, sim):
        system = sim.system
        skin = self.skin if self.skin is not None else 0.2 * float(system.radius.max())
        intact = getattr(sim, "bond_intact", None)
        self.broken_count = getattr(sim, "bond_broken_count", None)
        self.broken_seen = 0
        self.neighbours = NeighbourList(system, skin, self.max_partners, self.max_steps,
                                        self.exclude_bonded, intact,
                                        width=history_width(self.rolling))
        self.c = ti.field(ti.f64, 9)
        rolling = self.rolling.constants() if self.rolling else [0.0] * 3
        self.c.from_numpy(np.asarray(self.constants + rolling, float))

    def pair_count(self) -> int:
        return self.neighbours.n  # one launch index per particle i: its partners j > i

    def pair_force(self, sim):
        nl, state = self.neighbours, sim.particles
        nl.build(state, sim.space)
        tangential, rot, reach = self.tangential, state.rotation, self.reach
        partner, count, hist, separation = nl.partner, nl.count, nl.hist, nl.separation
        v, w, f, torque = state.v, state.w, state.f, state.torque
        radius, inv_mass, c_field = state.radius, state.inv_mass, self.c
        respond = build_contact_response(self.model, tangential, self.rolling)
        rolls, width = self.rolling is not None, nl.width

        @ti.func
        def pair(i, dt):
            # particle i's contacts with its partners j > i: i's force and torque summed
            # here and added once, each j's added as it comes
            c = ti.Vector([c_field[q] for q in ti.static(range(6))], dt=ti.f64)
            cr = ti.Vector([c_field[6 + q] for q in ti.static(range(3))], dt=ti.f64)
            f_i, t_i = vec(0.0, 0.0, 0.0), vec(0.0, 0.0, 0.0)
            for s in range(count[i]):
                j = partner[i, s]
                d = separation(i, j)
                dist = d.norm()
                delta = reach * (radius[i] + radius[j]) - dist
                if delta > 0.0 and dist > 0.0:
                    n = d / dist
                    a_i = reach * radius[i] - 0.5 * delta
                    a_j = reach * radius[j] - 0.5 * delta
                    v_rel = v[i] - v[j]
                    if ti.static(rot):
                        v_rel -= (a_i * w[i] + a_j * w[j]).cross(n)
                    r_star = reach * radius[i] * radius[j] / (radius[i] + radius[j])
                    m_star = 1.0 / (inv_mass[i] + inv_mass[j])
                    w_rel = vec(0.0, 0.0, 0.0)
                    if ti.static(rolls):
                        w_rel = w[i] - w[j]
                    force, roll, h = respond(c, cr, delta, n, v_rel, w_rel, r_star, m_star,
                                             hist[i, s], dt)
                    hist[i, s] = h
                    f_i += force
                    f[j] -= force
                    if ti.static(tangential and rot):
                        f_t = force - force.dot(n) * n
                        t_i += -a_i * n.cross(f_t)
                        torque[j] += -a_j * n.cross(f_t)
                    if ti.static(rolls):
                        t_i += roll
                        torque[j] -= roll
                else:
                    hist[i, s] = ti.Vector([0.0] * width, dt=ti.f64)
            f[i] += f_i
            if ti.static(rot):
                torque[i] += t_i

        return pair

    def before_launch(self, sim, n: int) -> int:
        if self.broken_count is not None:  # pairs of bonds broken since the build join the list
            broken = int(self.broken_count[None])
            if broken != self.broken_seen:
                self.broken_seen = broken
                self.neighbours.rebuild()
        return self.neighbours.steps_allowed(n, sim.dt, self.extra_accel(sim))

    @staticmethod
    def extra_accel(sim) -> float:
        """The largest acceleration (m/s²) of the particle terms the force sums do not hold
        (gravity), for the neighbour list's reach."""
        from tibpm.engine.terms.gravity import Gravity

        g = [np.linalg.norm(t.g) / t.mass_scale for t in sim.terms if isinstance(t, Gravity)]
        return float(max(g, default=0.0))

    def reset(self, sim):
        self.neighbours.clear()
        self.broken_seen = 0

    def stable_dt(self, sim) -> float:
        """2/ω of the stiffest pair at the largest expected overlap (``max_overlap`` of the
        smaller radius): the two smallest particles, for the largest ω."""
        system = sim.system
        order = np.argsort(system.mass)
        i, j = order[0], order[min(1, len(order) - 1)]
        r_star = (self.reach * system.radius[i] * system.radius[j]
                  / (system.radius[i] + system.radius[j]))
        m_star = 1.0 / (1.0 / sim.mass[i] + 1.0 / sim.mass[j])
        overlap = self.max_overlap * self.reach * min(system.radius[i], system.radius[j])
        return 2.0 / contact_omega(self.constants, self.model, r_star, m_star, overlap,
                                   self.rolling)

    def record(self, sim) -> dict:
        nl = self.neighbours
        return {"neighbour_rebuilds": (np.array(nl.rebuilds), "1",
                                       "neighbour-list rebuilds after the first build"),
                "neighbour_rebuild_seconds": (np.array(nl.rebuild_seconds), "s",
                                              "wall time of those rebuilds")}

    def describe(self) -> str:
        kind = "Hertz–Mindlin" if self.model == "hertz" else "linear spring–dashpot"
        mat = self.material
        friction = f", Coulomb μ = {mat.friction:g}" if self.tangential else ", frictionless"
        return (f"contacts: {kind} (E = {mat.E:g} Pa, ν = {mat.nu:g}, e = {mat.restitution:g}"
                f"{friction}), Verlet list skin {self.skin or '0.2 r_max'} m"
                + (f", rolling resistance μ_r = {self.rolling.friction:g}" if self.rolling
                   else "")
                + ("" if self.exclude_bonded else ", bonded pairs too")
                + (f", touching at {self.reach:g} × (r_i + r_j)" if self.reach != 1 else ""))
