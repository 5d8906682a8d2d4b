"""Bond breakage: a bond breaks, for good, at the first step where its normal strain exceeds
``strain`` (ε = (|d| − L)/L, tension positive), or its stresses exceed the strengths of the
PFC parallel bond / LAMMPS BPM criterion: σ = F_n/A + |M_b| R_b/I ≥ ``tensile`` or
τ = |F_t|/A + |M_t| R_b/J ≥ ``shear`` (Pa; A = πR_b², I = πR_b⁴/4, J = 2I; F_n > 0 in
tension; the moments only when they are on). A broken bond exerts no force or torque from the
step it breaks, and its pair is handed to the contact search (the neighbour list is rebuilt at
the next launch). Recorded: the broken count, each broken bond's time of breaking (s, −1 while
intact) and where (the midpoint of its particles then, m).

The term sets ``pair_loop`` (with no pairs of its own): a simulation with breakage takes the
atomic accumulation, as contacts do.
"""

import math

import numpy as np
import taichi as ti

from tibpm.engine.fields import FieldGroup
from tibpm.engine.terms.base import ForceTerm, no_pair_force
from tibpm.laws.params import plain

vec = ti.types.vector(3, ti.f64)


class BondBreakage(ForceTerm):
    name = "bond breakage"
    pair_loop = True
    edits_bonds = True

    def __init__(self, strain: float | None = None, tensile: float | None = None,
                 shear: float | None = None):
        for key, value in (("strain", strain), ("tensile", tensile), ("shear", shear)):
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"bond breakage {key} = {plain(value)!r}: expected a positive "
                                 "number")
        if strain is None and tensile is None and shear is None:
            raise ValueError("bond breakage: give strain, tensile or shear")
        inf = float("inf")
        self.strain = inf if strain is None else float(strain)
        self.tensile = inf if tensile is None else float(tensile)
        self.shear = inf if shear is None else float(shear)

    def allocate(self, sim):
        self.n_bonds = sim.system.n_bonds
        nb = max(1, self.n_bonds)
        group = FieldGroup()
        sim.bond_intact = self.intact = group.field(ti.i32, nb)
        self.broken_time = group.field(ti.f64, nb)
        self.broken_at = group.field(ti.f64, nb, 3)
        sim.bond_broken_count = self.count = group.field(ti.i32, ())
        self.now = group.field(ti.f64, ())
        group.finalize()
        self.reset(sim)

    def reset(self, sim):
        self.intact.fill(1)
        self.broken_time.fill(-1.0)
        self.broken_at.fill(0.0)
        self.count[None] = 0

    def pair_count(self) -> int:
        return 0

    def pair_force(self, sim):
        return no_pair_force()

    def step_begin(self, sim):
        now = self.now

        @ti.func
        def begin(t_new, dt):
            now[None] = t_new

        return begin

    def bond_filter(self, sim, geometry):
        """ti.func (b, i, j, force_i, torque_i, torque_j) -> the same, zero for a broken bond."""
        x, box, space = sim.particles.x, sim.box, sim.space
        intact, broken_time, broken_at, count, now = (self.intact, self.broken_time,
                                                      self.broken_at, self.count, self.now)
        strain, tensile, shear, moments = self.strain, self.tensile, self.shear, sim.moments

        @ti.func
        def check(b, i, j, force, torque_i, torque_j):
            f_out, ti_out, tj_out = force, torque_i, torque_j
            if intact[b] == 1:
                g = geometry(b)
                rest, rb, frac = g[0], g[1], g[2]
                box_v = [box[None][a] for a in ti.static(range(3))]
                d3 = space.wrap_axes([x[j][c] - x[i][c] for c in ti.static(range(3))], box_v)
                d = vec(d3[0], d3[1], d3[2])
                dist = d.norm()
                n = d / dist
                area = math.pi * rb * rb
                f_n = force.dot(n)
                sigma = f_n / area
                tau = (force - f_n * n).norm() / area
                if ti.static(moments):
                    a_i = dist * frac
                    m = ((dist - a_i) * torque_i - a_i * torque_j) / dist
                    m_t = m.dot(n)
                    inertia = 0.25 * math.pi * rb ** 4
                    sigma += (m - m_t * n).norm() * rb / inertia
                    tau += ti.abs(m_t) * rb / (2.0 * inertia)
                if (dist - rest) / rest > strain or sigma >= tensile or tau >= shear:
                    intact[b] = 0
                    broken_time[b] = now[None]
                    broken_at[b] = x[i] + 0.5 * d
                    ti.atomic_add(count[None], 1)
            if intact[b] == 0:
                f_out = vec(0.0, 0.0, 0.0)
                ti_out = vec(0.0, 0.0, 0.0)
                tj_out = vec(0.0, 0.0, 0.0)
            return f_out, ti_out, tj_out

        return check

    def broken(self) -> np.ndarray:
        """Indices (K,) of the broken bonds."""
        return np.flatnonzero(self.intact.to_numpy()[: self.n_bonds] == 0)

    def record(self, sim) -> dict:
        nb = sim.system.n_bonds
        return {"broken_bonds": (np.array(int(self.count[None])), "1", "broken bonds"),
                "bond_broken_time": (self.broken_time.to_numpy()[:nb], "s",
                                     "time each bond broke (-1: intact)"),
                "bond_broken_at": (self.broken_at.to_numpy()[:nb], "m",
                                   "where each bond broke (its midpoint then)")}

    def describe(self) -> str:
        parts = [f"{k} {v:g}{u}" for k, v, u in (("strain", self.strain, ""),
                                                 ("tensile", self.tensile, " Pa"),
                                                 ("shear", self.shear, " Pa"))
                 if v != float("inf")]
        return "bond breakage at " + ", ".join(parts)
