"""Prescribed motion profiles of particle groups (plates, walls, driven layers).

A group's displacement from its reference positions (m) at time t (s, the simulation clock):

    d(t) = offset + amplitude · sin(ω t + phase) + velocity · t + table(t)

``table`` is piecewise: knots t_0 < t_1 < … with displacements d_k; between knots the
displacement is d_k + v_k τ + ½ a_k τ² (τ = t − t_k). A displacement table is linear between
its knots (v_k the slope, a_k = 0); a velocity table (velocities u_k at the knots, linear in
between) is integrated exactly from d_0 = 0. Before t_0 the group is at d_0; after the last
knot it holds the last displacement. So a compress–hold–return history is one table.

``offset`` keeps a group where it is when its motion changes mid-run: :meth:`Motion.rebased`
sets it so that the new motion starts from the old one's displacement at the change.

A group may also turn rigidly: with ``spin`` Ω (rad/s) about ``center`` c (m), a particle's
position is c + R(Ω t)(x_ref − c) + d(t) and its angular velocity Ω (R the rotation by |Ω| t
about Ω/|Ω|, on the simulation clock; a turning motion is set from t = 0, not rebased).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from tibpm.laws.params import plain

#: knots a table may have (a field per group of this length)
MAX_KNOTS = 32


@dataclass(frozen=True)
class Motion:
    """A group's prescribed motion; SI units (m, m/s, rad/s, s). ``table_kind`` is
    "displacement" or "velocity"; ``table_times`` (K,) s, ``table_values`` (K, 3) m or m/s."""

    amplitude: tuple = (0.0, 0.0, 0.0)
    omega: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)
    phase: float = 0.0
    table_times: tuple = ()
    table_values: tuple = ()
    table_kind: str = "displacement"
    offset: tuple = (0.0, 0.0, 0.0)
    spin: tuple = (0.0, 0.0, 0.0)
    center: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("amplitude", "velocity", "offset", "spin", "center"):
            value = np.asarray(getattr(self, name), float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(f"motion {name} = {plain(getattr(self, name))!r}: expected 3 "
                                 "finite numbers")
        if not (np.isfinite(self.omega) and np.isfinite(self.phase)):
            raise ValueError(f"motion omega = {plain(self.omega)!r}, phase = "
                             f"{plain(self.phase)!r}: finite")
        if self.table_kind not in ("displacement", "velocity"):
            raise ValueError(f"motion table_kind = {self.table_kind!r}: expected "
                             "'displacement' or 'velocity'")
        t = np.asarray(self.table_times, float)
        if len(t):
            vals = np.asarray(self.table_values, float)
            if vals.shape != (len(t), 3):
                raise ValueError(f"motion table_values: shape {vals.shape}, expected "
                                 f"({len(t)}, 3) for {len(t)} knots")
            if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
                raise ValueError(f"motion table_times = {list(t)}: must increase strictly")
            if len(t) > MAX_KNOTS:
                raise ValueError(f"motion table: {len(t)} knots, at most {MAX_KNOTS}")

    @property
    def turns(self) -> bool:
        return bool(np.any(np.asarray(self.spin, float) != 0.0))

    @property
    def has_table(self) -> bool:
        return len(self.table_times) > 0

    def knots(self) -> np.ndarray:
        """(K, 10): t_k, d_k (3), v_k (3), a_k (3) of the table's segments."""
        t = np.asarray(self.table_times, float)
        vals = np.asarray(self.table_values, float).reshape(len(t), 3)
        out = np.zeros((len(t), 10))
        out[:, 0] = t
        if not len(t):
            return out
        dt = np.diff(t)[:, None]
        if self.table_kind == "displacement":
            out[:, 1:4] = vals
            out[:-1, 4:7] = np.diff(vals, axis=0) / dt
        else:
            acc = np.diff(vals, axis=0) / dt
            disp = np.zeros_like(vals)
            disp[1:] = np.cumsum(vals[:-1] * dt + 0.5 * acc * dt * dt, axis=0)
            out[:, 1:4] = disp
            out[:-1, 4:7] = vals[:-1]
            out[:-1, 7:10] = acc
        return out

    def displacement(self, t: float) -> np.ndarray:
        """d(t) (3,) m, evaluated on the host (the kernels evaluate the same formula)."""
        d = (np.asarray(self.offset, float)
             + np.asarray(self.amplitude, float) * np.sin(self.omega * t + self.phase)
             + np.asarray(self.velocity, float) * t)
        if self.has_table:
            k = self.knots()
            if t <= k[0, 0]:
                return d + k[0, 1:4]
            i = min(int(np.searchsorted(k[:, 0], t, side="right")) - 1, len(k) - 1)
            tau = t - k[i, 0] if i < len(k) - 1 else 0.0
            d = d + k[i, 1:4] + k[i, 4:7] * tau + 0.5 * k[i, 7:10] * tau * tau
        return d

    def rebased(self, previous: "Motion | None", t: float) -> "Motion":
        """This motion with the offset that makes d(t) equal ``previous``'s d(t) (continuity
        at a change of motion at time t; no previous motion: the group is at rest at d = 0)."""
        if self.turns or (previous is not None and previous.turns):
            raise ValueError("a turning motion (spin) is set from t = 0 and not changed: "
                             "pass continuous=False to replace it")
        here = previous.displacement(t) if previous is not None else np.zeros(3)
        own = replace(self, offset=(0.0, 0.0, 0.0)).displacement(t)
        return replace(self, offset=tuple(float(v) for v in here - own))


#: the older name (a sine and a constant velocity), kept for existing code
GroupMotion = Motion


@dataclass
class MotionFields:
    """Taichi fields of the groups' motions (G groups): prescribed flag, sine, velocity, offset,
    and when any motion has a table, its knots (G, MAX_KNOTS, 10) and knot count."""

    n_groups: int
    tables: bool
    turning: bool = False
    fields: dict = field(default_factory=dict)

    def allocate(self):
        import taichi as ti

        g = self.n_groups
        self.fields = {"prescribed": ti.field(ti.i32, g), "amp": ti.Vector.field(3, ti.f64, g),
                       "vel": ti.Vector.field(3, ti.f64, g), "omega": ti.field(ti.f64, g),
                       "phase": ti.field(ti.f64, g), "offset": ti.Vector.field(3, ti.f64, g)}
        if self.turning:
            self.fields["spin"] = ti.Vector.field(3, ti.f64, g)
            self.fields["center"] = ti.Vector.field(3, ti.f64, g)
        if self.tables:
            self.fields["knots"] = ti.field(ti.f64, (g, MAX_KNOTS, 10))
            self.fields["n_knots"] = ti.field(ti.i32, g)
        return self

    def write(self, group: int, motion: Motion):
        """Group ``group``'s row of the fields from ``motion``, in one launch of
        :meth:`_row_writer`'s kernel (not a Python-scope store per value, each a kernel of its
        own at its first use)."""
        row = [1.0, *map(float, motion.amplitude), *map(float, motion.velocity),
               float(motion.omega), float(motion.phase), *map(float, motion.offset)]
        if self.turning:
            row += [*map(float, motion.spin), *map(float, motion.center)]
        elif motion.turns:
            raise ValueError("this Simulation was built without turning motions: pass the "
                             "turning motion to the constructor")
        if not hasattr(self, "_put_row"):
            self._put_row = self._row_writer()
        self._put_row(int(group), np.array(row, float))
        if self.tables:
            f = self.fields
            k = motion.knots()
            f["n_knots"][group] = len(k)
            for i in range(len(k)):
                for c in range(10):
                    f["knots"][group, i, c] = float(k[i, c])
        elif motion.has_table:
            raise ValueError("this Simulation was built without motion tables: pass "
                             "motions with their tables to the constructor")

    def _row_writer(self):
        """A kernel put_row(g, row): row g of prescribed (1), amp, vel, omega, phase, offset
        (and spin, center when turning) from the f64 values ``row`` in that order (exact:
        the flag 1 and every f64 pass unchanged)."""
        import taichi as ti

        names = ["prescribed", "amp", "vel", "omega", "phase", "offset"]
        names += ["spin", "center"] if self.turning else []
        specs, offset = [], 0
        for name in names:
            fld = self.fields[name]
            width = fld.n if hasattr(fld, "n") else 0
            specs.append((fld, offset, width))
            offset += max(1, width)

        def put_row(g, row):
            for m in ti.static(range(len(specs))):
                fld, at, width = ti.static(specs[m][0], specs[m][1], specs[m][2])
                if ti.static(width == 0):
                    fld[g] = ti.cast(row[at], fld.dtype)
                else:
                    for c in ti.static(range(width)):
                        fld[g][c] = row[at + c]

        # the annotations as objects (this module's are strings: from __future__ annotations)
        put_row.__annotations__ = {"g": ti.i32, "row": ti.types.ndarray(dtype=ti.f64, ndim=1)}
        return ti.kernel(put_row)

    def displacement_func(self):
        """A Taichi function displacement(g, t) -> (3,) m: the formula of
        :meth:`Motion.displacement` on these fields."""
        import taichi as ti

        f, tables = self.fields, self.tables
        amp, vel, omega, phase, offset = f["amp"], f["vel"], f["omega"], f["phase"], f["offset"]
        knots, n_knots = (f["knots"], f["n_knots"]) if tables else (None, None)

        @ti.func
        def table(gi, t):
            d = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
            n = n_knots[gi]
            if n > 0:
                k = 0
                for i in range(1, n):
                    if t >= knots[gi, i, 0]:
                        k = i
                tau = ti.max(t - knots[gi, k, 0], 0.0)
                if k == n - 1:
                    tau = 0.0
                for c in ti.static(range(3)):
                    d[c] = (knots[gi, k, 1 + c] + knots[gi, k, 4 + c] * tau
                            + 0.5 * knots[gi, k, 7 + c] * tau * tau)
            return d

        @ti.func
        def displacement(gi, t):
            d = offset[gi] + amp[gi] * ti.sin(omega[gi] * t + phase[gi]) + vel[gi] * t
            if ti.static(tables):
                d += table(gi, t)
            return d

        return displacement

    def placement_func(self, point0, at, velocity):
        """A Taichi function place(g, t_new, dt) that moves group g's point to t_new: at[g] =
        point0[g] + d(t_new) (m) and velocity[g] = (d(t_new) − d(t_new − dt))/dt (m/s), the
        step's mean velocity; point0, at, velocity: (G,) fields of 3-vectors."""
        import taichi as ti

        displacement = self.displacement_func()

        @ti.func
        def place(g, t_new, dt):
            d_new = displacement(g, t_new)
            at[g] = point0[g] + d_new
            velocity[g] = (d_new - displacement(g, t_new - dt)) / dt

        return place
