"""Bond renewal: a transient network whose bonds break once their pair has moved too far from
the bond's reference geometry and re-form, stress-free, between the present neighbours.

Every ``every`` steps, on the host: an intact bond of reference length L and reference
direction m (its unit axis when it formed) whose pair is now at d breaks when
ε = |d|/L − 1 > ``stretch`` or < −``compression``, or when the angle between d and m exceeds
``turn`` (rad), and with ``break_beyond_reach`` when its pair is farther apart than
λ (r_i + r_j), the distance new bonds form within (the network is then every present pair within
reach, as the packing's at rest: a steady coordination). Then every pair (i, j) closer than λ (r_i + r_j) (λ = ``bond_lambda``, a
k-d tree of the present centres, scipy ``cKDTree``) that holds no intact bond gets one in a
free slot of the bond fields (a broken bond's, or a spare one), shortest pairs first while
slots last: reference length L = |d|, axis m = d/|d|, bond radius by ``radius_mode``
(:func:`tibpm.sample.bonding.bond_radius`), the law history zero (no force) and the bond frame
made anew from the axis. The bond fields have a fixed capacity: :func:`with_spare_bonds` gives
a system ``spare`` more slots, each inactive until a bond forms there. A broken or spare slot
exerts no force (as :class:`~tibpm.engine.terms.breakage.BondBreakage`'s broken bonds). In
the bond loop, at every step, an intact bond whose pair has come closer than ``floor``
(r_i + r_j) or whose force is not finite is dropped (its slot freed): a pair passing through
each other would turn its bond's axis by π in a step, where the frame update is singular.

Recorded: bonds broken and formed so far, candidates left without a slot, the intact count,
the mean coordination 2B/N, the bond-orientation (fabric) tensor ⟨m ⊗ m⟩ of the intact bonds'
present axes (3, 3), Σ |d|³ over intact bonds (m³; with area-matched bonds the network's
viscosity scales with it per volume), and the host time of the renewals (s).

The term sets ``pair_loop`` (no pairs of its own): its simulation takes the atomic
accumulation, whose bond loop reads the bond fields as they are, so slots may change between
launches. Open samples only (no periodic axis, no deforming cell).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import taichi as ti

from tibpm.engine.fields import FieldGroup
from tibpm.engine.terms.base import ForceTerm, no_pair_force

vec = ti.types.vector(3, ti.f64)


def with_spare_bonds(system, spare: int):
    """``system`` with ``spare`` (≥ 0) more bond slots after its own bonds, copies of its
    bonds in turn (a finite geometry for the kinematics; inactive under
    :class:`BondRenewal` with ``active`` = the original count)."""
    spare = int(spare)
    if spare < 0:
        raise ValueError(f"spare bonds = {spare!r}: expected ≥ 0")
    if spare == 0 or system.n_bonds == 0:
        return system
    take = np.arange(spare) % system.n_bonds

    def grown(a):
        return np.concatenate([a, a[take]])

    return dataclasses.replace(system, bond_i=grown(system.bond_i), bond_j=grown(system.bond_j),
                               rest_length=grown(system.rest_length),
                               bond_radius=grown(system.bond_radius))


def longest_bonds(system, bond_lambda: float, stretch: float, radius_mode: str = "area_matched",
                  radius_fraction: float = 1.0):
    """``system`` with every bond at the longest length renewal keeps, L = λ (1 + stretch)
    (r_i + r_j), its radius by ``radius_mode``: with area-matched bonds (A/L = L) the stiffest
    network of these pairs, whose stable Δt bounds a renewed network's (new bonds form up to
    λ (r_i + r_j), longer and stiffer than a packing's at rest, and stretch to the limit)."""
    from tibpm.sample.bonding import bond_radius

    r_i, r_j = system.radius[system.bond_i], system.radius[system.bond_j]
    length = np.maximum(system.rest_length, bond_lambda * (1.0 + stretch) * (r_i + r_j))
    return dataclasses.replace(system, rest_length=length,
                               bond_radius=bond_radius(length, r_i, r_j, radius_mode,
                                                       radius_fraction))


def unit_frames(n: np.ndarray) -> np.ndarray:
    """(K, 3) unit vectors t₁ normal to the unit axes n (K, 3): n crossed with the Cartesian
    axis most normal to it (as the simulation's first frame)."""
    e = np.zeros_like(n)
    e[np.arange(len(n)), np.argmin(np.abs(n), axis=1)] = 1.0
    t = np.cross(n, e)
    return t / np.linalg.norm(t, axis=1, keepdims=True)


def closest_approach(x: np.ndarray, radius: np.ndarray) -> float:
    """The smallest |x_i − x_j|/(r_i + r_j) over the pairs of nearest neighbours (1: touching,
    0: one centre on another), positions (N, 3) m, radii (N,) m."""
    from scipy.spatial import cKDTree

    if len(x) < 2:
        return float("inf")
    dist, nearest = cKDTree(x).query(x, k=2)
    return float(np.min(dist[:, 1] / (radius + radius[nearest[:, 1]])))


class BondRenewal(ForceTerm):
    """stretch, compression: the strain limits (> 0; compression default = stretch);
    turn: the angle limit (rad, in (0, π]; None: no turn criterion); every: steps between
    renewals (≥ 1); bond_lambda: the bonding distance factor λ ≥ 1 of new bonds;
    radius_mode, radius_fraction: their bond radius rule; active: how many of the system's
    first bonds are intact at the start (None: all; the rest are spare slots);
    break_beyond_reach: bonds also break beyond λ (r_i + r_j); floor: the fraction of
    r_i + r_j below which a bond is dropped at once."""

    name = "bond_renewal"
    pair_loop = True
    edits_bonds = True

    def __init__(self, stretch: float, compression: float | None = None,
                 turn: float | None = None, every: int = 20, bond_lambda: float = 1.05,
                 radius_mode: str = "area_matched", radius_fraction: float = 1.0,
                 active: int | None = None, break_beyond_reach: bool = False,
                 floor: float = 0.25):
        compression = stretch if compression is None else compression
        for key, value in (("stretch", stretch), ("compression", compression)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"bond renewal {key} = {value!r}: expected a positive strain")
        if turn is not None and not (math.isfinite(turn) and 0 < turn <= math.pi):
            raise ValueError(f"bond renewal turn = {turn!r}: expected an angle in (0, π] rad")
        if not (isinstance(every, (int, np.integer)) and every >= 1):
            raise ValueError(f"bond renewal every = {every!r}: expected an integer ≥ 1 (steps)")
        if not (math.isfinite(bond_lambda) and bond_lambda >= 1):
            raise ValueError(f"bond renewal bond_lambda = {bond_lambda!r}: expected λ ≥ 1")
        if radius_mode not in ("area_matched", "fraction"):
            raise ValueError(f"bond renewal radius_mode = {radius_mode!r}: expected "
                             "'area_matched' or 'fraction'")
        self.stretch, self.compression = float(stretch), float(compression)
        self.turn = None if turn is None else float(turn)
        self.every, self.bond_lambda = int(every), float(bond_lambda)
        self.radius_mode, self.radius_fraction = radius_mode, float(radius_fraction)
        self.active = active
        self.break_beyond_reach = bool(break_beyond_reach)
        if not (math.isfinite(floor) and 0 <= floor < 1):
            raise ValueError(f"bond renewal floor = {floor!r}: expected a fraction in [0, 1)")
        self.floor = float(floor)
        self._zero_counters()

    def _zero_counters(self):
        self.broken, self.formed, self.short, self.renewals = 0, 0, 0, 0
        self.renewal_seconds = 0.0
        self.next_renewal = self.every

    # ------------------------------------------------------------------ building
    def allocate(self, sim):
        if getattr(sim, "bond_intact", None) is not None:
            raise ValueError("bond renewal: another term (bond breakage) already marks broken "
                             "bonds; renewal breaks bonds itself, give one of them")
        if any(sim.space.periodic) or sim.space.deforms:
            raise ValueError(f"bond renewal: open samples only (periodic axes "
                             f"{tuple(bool(p) for p in sim.space.periodic)})")
        system = sim.system
        self.n_bonds = nb = system.n_bonds
        active = nb if self.active is None else int(self.active)
        if not 0 <= active <= nb:
            raise ValueError(f"bond renewal active = {self.active!r}: expected 0..{nb} "
                             "(the system's bond slots)")
        self.n_active0 = active
        group = FieldGroup()
        sim.bond_intact = self.intact = group.field(ti.i32, max(1, nb))
        self.ref_axis = group.field(ti.f64, max(1, nb), 3)
        self.dropped = group.field(ti.i32, ())
        group.finalize()
        self.reset(sim)

    def reset(self, sim):
        """The system's bonds (the first ``active`` intact, along their rest axes), counters
        zero. The simulation's reset then zeroes the history and sets the frames."""
        system, nb = sim.system, self.n_bonds
        flags = np.zeros(max(1, nb), np.int32)
        flags[:self.n_active0] = 1
        self.intact.from_numpy(flags)
        axis = np.zeros((max(1, nb), 3))
        if nb:
            d = system.position[system.bond_j] - system.position[system.bond_i]
            axis[:nb] = d / np.linalg.norm(d, axis=1, keepdims=True)
            r_i, r_j = system.radius[system.bond_i], system.radius[system.bond_j]
            sim.storage.fill(sim.bond_ij, np.stack([system.bond_i, system.bond_j],
                                                   1).astype(np.int32))
            sim.storage.fill(sim.bond_geom, np.stack(
                [system.rest_length, system.bond_radius, r_i / (r_i + r_j),
                 np.pi * system.bond_radius ** 2 / system.rest_length], 1))
        self.ref_axis.from_numpy(axis)
        self.dropped[None] = 0
        self._zero_counters()
        self.next_renewal = getattr(sim, "step_count", 0) + self.every

    def pair_count(self) -> int:
        return 0

    def pair_force(self, sim):
        return no_pair_force()

    def bond_filter(self, sim, geometry):
        """ti.func (b, i, j, force_i, torque_i, torque_j) -> the same, zero for a slot with no
        intact bond; a bond closer than the floor or with a non-finite force dropped."""
        intact, dropped, floor = self.intact, self.dropped, self.floor
        x, radius = sim.particles.x, sim.particles.radius

        @ti.func
        def held(b, i, j, force, torque_i, torque_j):
            f_out, ti_out, tj_out = force, torque_i, torque_j
            if intact[b] == 1:
                near = (x[j] - x[i]).norm() < floor * (radius[i] + radius[j])
                size = force.norm_sqr() + torque_i.norm_sqr() + torque_j.norm_sqr()
                if near or not (size < 1e300):
                    intact[b] = 0
                    ti.atomic_add(dropped[None], 1)
            if intact[b] == 0:
                f_out = vec(0.0, 0.0, 0.0)
                ti_out = vec(0.0, 0.0, 0.0)
                tj_out = vec(0.0, 0.0, 0.0)
            return f_out, ti_out, tj_out

        return held

    # ------------------------------------------------------------------ renewal
    def before_launch(self, sim, n: int) -> int:
        if sim.step_count >= self.next_renewal:
            self.renew(sim)
            self.next_renewal = sim.step_count + self.every
        return min(n, self.next_renewal - sim.step_count)

    def _bonds(self, sim):
        nb = self.n_bonds
        return (sim.bond_ij.to_numpy()[:nb].astype(np.int64), sim.bond_geom.to_numpy()[:nb],
                self.intact.to_numpy()[:nb])

    def renew(self, sim, x: np.ndarray | None = None):
        """Break the bonds past the limits and form new ones between the present neighbours
        (positions ``x`` (N, 3) m; default the simulation's)."""
        from scipy.spatial import cKDTree

        from tibpm.sample.bonding import bond_radius

        start = time.perf_counter()
        x = sim.x.to_numpy() if x is None else np.asarray(x, float)
        ij, geom, intact = self._bonds(sim)
        axis = self.ref_axis.to_numpy()[:self.n_bonds]
        d = x[ij[:, 1]] - x[ij[:, 0]]
        dist = np.linalg.norm(d, axis=1)
        strain = dist / geom[:, 0] - 1.0
        on = intact == 1
        gone = on & ((strain > self.stretch) | (strain < -self.compression))
        if self.break_beyond_reach:
            r = sim.system.radius
            gone |= on & (dist > self.bond_lambda * (r[ij[:, 0]] + r[ij[:, 1]]))
        if self.turn is not None:
            cos = np.einsum("bc,bc->b", d, axis) / np.where(dist > 0, dist, 1.0)
            gone |= on & (cos < math.cos(self.turn))
        intact[gone] = 0
        self.broken += int(gone.sum())
        # the present neighbours without an intact bond, shortest first
        r = sim.system.radius
        n = len(r)
        pairs = cKDTree(x).query_pairs(self.bond_lambda * 2.0 * float(r.max()),
                                       output_type="ndarray").astype(np.int64)
        if len(pairs):
            pairs.sort(axis=1)
            dp = x[pairs[:, 1]] - x[pairs[:, 0]]
            lp = np.linalg.norm(dp, axis=1)
            near = (lp < self.bond_lambda * (r[pairs[:, 0]] + r[pairs[:, 1]])) & (lp > 0)
            pairs, dp, lp = pairs[near], dp[near], lp[near]
            held = ij[intact == 1]
            held_keys = np.minimum(held[:, 0], held[:, 1]) * n + np.maximum(held[:, 0],
                                                                            held[:, 1])
            new = ~np.isin(pairs[:, 0] * n + pairs[:, 1], held_keys)
            pairs, dp, lp = pairs[new], dp[new], lp[new]
            order = np.argsort(lp, kind="stable")
            free = np.flatnonzero(intact == 0)
            k = min(len(free), len(order))
            self.short += len(order) - k
            take, slots = order[:k], free[:k]
            if k:
                self._form(sim, slots, pairs[take], dp[take], lp[take], ij, geom, intact,
                           axis, bond_radius)
        self.intact.from_numpy(self._padded(intact, 1))
        self.renewals += 1
        self.renewal_seconds += time.perf_counter() - start

    def _form(self, sim, slots, pairs, d, length, ij, geom, intact, axis, bond_radius):
        """Write new bonds (pairs (K, 2), separations d (K, 3) m, lengths (K,) m) into the
        bond slots ``slots`` (K,), stress-free."""
        r = sim.system.radius
        r_i, r_j = r[pairs[:, 0]], r[pairs[:, 1]]
        rb = bond_radius(length, r_i, r_j, self.radius_mode, self.radius_fraction)
        m = d / length[:, None]
        ij[slots] = pairs
        geom[slots] = np.stack([length, rb, r_i / (r_i + r_j), np.pi * rb ** 2 / length], 1)
        intact[slots] = 1
        axis[slots] = m
        sim.storage.fill(sim.bond_ij, ij.astype(np.int32))
        sim.storage.fill(sim.bond_geom, geom)
        self.ref_axis.from_numpy(self._padded(axis, 3))
        hist = sim.hist.to_numpy()
        hist[slots] = 0.0
        lay = sim.layout
        if lay.axis:
            hist[slots, lay.axis:lay.axis + 3] = m
            hist[slots, lay.frame:lay.frame + 3] = unit_frames(m)
        sim.hist.from_numpy(hist)
        self.formed += len(slots)

    def _padded(self, values, width):
        out = np.zeros((max(1, self.n_bonds),) + (() if width == 1 else (width,)),
                       values.dtype)
        out[:len(values)] = values
        return out

    # ------------------------------------------------------------------ read-outs
    def structure(self, sim) -> dict:
        """The intact network at the present positions: ``bonds`` (count), ``coordination``
        2B/N, ``fabric`` (3, 3) ⟨m ⊗ m⟩ of the present unit axes, ``cube_sum`` Σ|d|³ (m³),
        ``closest`` (:func:`closest_approach`)."""
        ij, _, intact = self._bonds(sim)
        x = sim.x.to_numpy()
        on = ij[intact == 1]
        d = x[on[:, 1]] - x[on[:, 0]]
        dist = np.linalg.norm(d, axis=1)
        m = d / np.where(dist > 0, dist, 1.0)[:, None]
        fabric = m.T @ m / max(1, len(m))
        return {"bonds": len(on), "coordination": 2.0 * len(on) / max(1, len(x)),
                "fabric": fabric, "cube_sum": float(np.sum(dist ** 3)),
                "closest": closest_approach(x, sim.system.radius)}

    def record(self, sim) -> dict:
        s = self.structure(sim)
        return {"renewal_broken": (np.array(self.broken), "1", "bonds broken by renewal so far"),
                "renewal_formed": (np.array(self.formed), "1", "bonds formed by renewal so far"),
                "renewal_dropped": (np.array(int(self.dropped[None])), "1",
                                    "bonds dropped in a step (closer than the floor, or a "
                                    "non-finite force) so far"),
                "renewal_short": (np.array(self.short), "1",
                                  "neighbour pairs left unbonded for want of a free slot"),
                "intact_bonds": (np.array(s["bonds"]), "1", "intact bonds"),
                "coordination": (np.array(s["coordination"]), "1",
                                 "mean intact bonds per particle 2B/N"),
                "bond_fabric": (s["fabric"], "1",
                                "bond-orientation tensor <m m> of the intact bonds"),
                "bond_cube_sum": (np.array(s["cube_sum"]), "m3",
                                  "sum of the intact bonds' cubed lengths"),
                "closest_approach": (np.array(s["closest"]), "1",
                                     "smallest centre distance over r_i + r_j"),
                "renewal_seconds": (np.array(self.renewal_seconds), "s",
                                    "host time of the renewals")}

    def describe(self) -> str:
        limits = f"|strain| > {self.stretch:g}" if self.stretch == self.compression else (
            f"strain > {self.stretch:g} or < −{self.compression:g}")
        if self.turn is not None:
            limits += f" or a turn > {self.turn:g} rad"
        if self.break_beyond_reach:
            limits += " or beyond the bonding distance"
        return (f"bond renewal: bonds break at {limits} and re-form stress-free between "
                f"neighbours within λ = {self.bond_lambda:g} × (r_i + r_j), every "
                f"{self.every} steps")
