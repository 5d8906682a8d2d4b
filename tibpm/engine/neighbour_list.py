"""The contact neighbour list on Taichi: a cell list with a Verlet skin.

Each particle i keeps up to ``max_partners`` partners j > i closer than r_i + r_j + skin (or,
given ``cutoff`` c, m, closer than c + skin) at the last build, and a ``width``-vector of contact history per partner slot (the tangential
displacement ξ, m, and with rolling resistance the rolling displacement ξ_r), carried over to the new slot of the same pair at a rebuild. The list stays valid while no
particle has moved more than half the skin since the build; :meth:`NeighbourList.steps_allowed`
(called on the host before each launch) rebuilds it when that could happen within the next
step, and returns how many steps the next launch may run: half the remaining headroom at the
present largest speed and acceleration, at most ``max_steps``.

Cells: cubes of at least r_max·2 + skin over the system's box (positions outside the box fall
in the edge cells, so the search stays right, only slower); periodic axes wrap (at least three
cells along them). Bonded pairs are left out when ``exclude`` holds the bonds (a CSR per
particle), unless their bond has broken (``intact`` = 0).
"""

from __future__ import annotations

import math
import time

import numpy as np
import taichi as ti

from tibpm.engine.fields import FieldGroup
from tibpm.laws.params import plain

vec = ti.types.vector(3, ti.f64)


class NeighbourListFull(RuntimeError):
    pass


class NeighbourList:
    def __init__(self, system, skin: float, max_partners: int = 24, max_steps: int = 200,
                 exclude_bonds: bool = True, intact=None, max_cells: int | None = None,
                 width: int = 3, cutoff: float | None = None):
        n = system.n_particles
        if cutoff is not None and not (np.isfinite(cutoff) and cutoff > 0):
            raise ValueError(f"neighbour cutoff = {plain(cutoff)!r}: expected a positive length "
                             "in m (or None: r_i + r_j)")
        self.cutoff = None if cutoff is None else float(cutoff)
        if not (np.isfinite(skin) and skin > 0):
            raise ValueError(f"neighbour skin = {plain(skin)!r}: expected a positive length in m")
        if int(max_partners) < 1 or int(max_steps) < 1:
            raise ValueError(f"max_partners = {plain(max_partners)!r}, max_steps = "
                             f"{plain(max_steps)!r}: "
                             "expected positive integers")
        self.n, self.skin, self.m = n, float(skin), int(max_partners)
        self.max_steps = int(max_steps)
        self.periodic = tuple(bool(p) for p in system.periodic)
        cutoff = (2.0 * float(system.radius.max()) if self.cutoff is None
                  else self.cutoff) + self.skin
        lo, size = system.box[0].astype(float), system.box_size.astype(float)
        cap = max_cells or max(8 * n, 4096)
        cells = np.maximum(1, np.floor(size / cutoff)).astype(int)
        while np.prod(cells.astype(float)) > cap:
            cells = np.maximum(1, cells // 2)
        for a in range(3):
            if self.periodic[a] and cells[a] < 3:
                raise ValueError(f"periodic axis {a}: box {size[a]} m holds fewer than three "
                                 f"neighbour cells of {cutoff} m (the cutoff + skin)")
        self.cells = cells
        self.n_cells = int(np.prod(cells))
        # rebuilds after the first build, their wall time (s); the first build's (compile)
        self.rebuilds, self.rebuild_seconds, self.built = 0, 0.0, False
        self.first_build_seconds = 0.0
        group = FieldGroup()
        self.partner = group.field(ti.i32, (n, self.m))
        self.count = group.field(ti.i32, n)
        self.width = int(width)
        self.hist = group.field(ti.f64, (n, self.m), self.width)
        self.partner_old = group.field(ti.i32, (n, self.m))
        self.count_old = group.field(ti.i32, n)
        self.hist_old = group.field(ti.f64, (n, self.m), self.width)
        self.x_build = group.field(ti.f64, n, 3)
        self.cell_of = group.field(ti.i32, n)
        self.cell_count = group.field(ti.i32, self.n_cells)
        self.cell_start = group.field(ti.i32, self.n_cells + 1)
        self.cell_items = group.field(ti.i32, n)
        self.scalars = group.field(ti.f64, 4)  # max displacement², max speed, max accel, overflow
        self.grid = group.field(ti.f64, 2, 3)  # origin, cell size
        nb = system.n_bonds if exclude_bonds else 0
        self.excluding = nb > 0
        ends = np.concatenate([system.bond_i, system.bond_j])[: 2 * nb]
        others = np.concatenate([system.bond_j, system.bond_i])[: 2 * nb]
        ids = np.concatenate([np.arange(nb), np.arange(nb)])
        order = np.argsort(ends, kind="stable")
        start = np.zeros(n + 1, np.int32)
        np.cumsum(np.bincount(ends, minlength=n), out=start[1:])
        self.bond_start = group.field(ti.i32, n + 1)
        self.bond_other = group.field(ti.i32, max(1, 2 * nb))
        self.bond_id = group.field(ti.i32, max(1, 2 * nb))
        group.finalize()
        self.grid[0] = lo.tolist()
        self.grid[1] = (size / cells).tolist()
        self.bond_start.from_numpy(start)
        if nb:
            self.bond_other.from_numpy(others[order].astype(np.int32))
            self.bond_id.from_numpy(ids[order].astype(np.int32))
        self.intact = intact

    def build(self, state, space):
        """The kernels (called once the particle fields exist)."""
        n, m, n_cells = self.n, self.m, self.n_cells
        cells = [int(c) for c in self.cells]
        periodic, skin, box = self.periodic, self.skin, space.box
        x, v, f, radius, inv_mass = state.x, state.v, state.f, state.radius, state.inv_mass
        partner, count, hist = self.partner, self.count, self.hist
        partner_old, count_old, hist_old = self.partner_old, self.count_old, self.hist_old
        x_build, cell_of, cell_count, cell_start = (self.x_build, self.cell_of, self.cell_count,
                                                    self.cell_start)
        cell_items, scalars, grid = self.cell_items, self.scalars, self.grid
        bond_start, bond_other, bond_id = self.bond_start, self.bond_other, self.bond_id
        excluding, intact = self.excluding, self.intact
        has_intact = intact is not None
        width = self.width
        fixed = self.cutoff is not None
        fixed_cutoff = self.cutoff or 0.0

        @ti.func
        def cell_coords(p):
            c = ti.Vector([0, 0, 0], dt=ti.i32)
            for a in ti.static(range(3)):
                k = ti.cast(ti.floor((x[p][a] - grid[0][a]) / grid[1][a]), ti.i32)
                if ti.static(periodic[a]):
                    k = k % cells[a]
                else:
                    k = ti.min(ti.max(k, 0), cells[a] - 1)
                c[a] = k
            return c

        @ti.func
        def bonded(i, j):
            found = False
            if ti.static(excluding):
                for e in range(bond_start[i], bond_start[i + 1]):
                    if bond_other[e] == j:
                        alive = 1
                        if ti.static(has_intact):
                            alive = intact[bond_id[e]]
                        if alive != 0:
                            found = True
            return found

        @ti.func
        def separation(i, j):
            box_v = [box[None][a] for a in ti.static(range(3))]
            d = space.wrap_axes([x[i][c] - x[j][c] for c in ti.static(range(3))], box_v)
            return vec(d[0], d[1], d[2])

        @ti.kernel
        def rebuild():
            for i in range(n):  # only the filled slots: the carry below reads no others
                count_old[i] = count[i]
                for s in range(count[i]):
                    partner_old[i, s] = partner[i, s]
                    hist_old[i, s] = hist[i, s]
                x_build[i] = x[i]
            for c in range(n_cells):
                cell_count[c] = 0
            scalars[3] = 0.0
            for i in range(n):
                c = cell_coords(i)
                code = (c[0] * cells[1] + c[1]) * cells[2] + c[2]
                cell_of[i] = code
                ti.atomic_add(cell_count[code], 1)
            ti.loop_config(serialize=True)
            for c in range(n_cells + 1):
                if c == 0:
                    cell_start[0] = 0
                else:
                    cell_start[c] = cell_start[c - 1] + cell_count[c - 1]
            for c in range(n_cells):
                cell_count[c] = 0
            for i in range(n):
                code = cell_of[i]
                cell_items[cell_start[code] + ti.atomic_add(cell_count[code], 1)] = i
            for i in range(n):
                home = cell_coords(i)
                found = 0
                for o in ti.static(range(27)):
                    nb = home + ti.Vector([o // 9 - 1, (o // 3) % 3 - 1, o % 3 - 1], dt=ti.i32)
                    inside = True
                    for a in ti.static(range(3)):
                        if ti.static(periodic[a]):
                            nb[a] = (nb[a] + cells[a]) % cells[a]
                        elif nb[a] < 0 or nb[a] >= cells[a]:
                            inside = False
                    if inside:
                        code = (nb[0] * cells[1] + nb[1]) * cells[2] + nb[2]
                        for e in range(cell_start[code], cell_start[code + 1]):
                            j = cell_items[e]
                            if j > i:
                                reach = radius[i] + radius[j] + skin
                                if ti.static(fixed):
                                    reach = fixed_cutoff + skin
                                if separation(i, j).norm_sqr() < reach * reach:
                                    if not bonded(i, j):
                                        if found < m:
                                            partner[i, found] = j
                                        found += 1
                if found > m:
                    ti.atomic_max(scalars[3], ti.cast(found, ti.f64))
                    found = m
                count[i] = found
                for s in range(found):
                    j = partner[i, s]
                    carried = ti.Vector([0.0] * width, dt=ti.f64)
                    for t in range(count_old[i]):
                        if partner_old[i, t] == j:
                            carried = hist_old[i, t]
                    hist[i, s] = carried

        block = 1024
        n_blocks = (n + block - 1) // block

        @ti.kernel
        def measure():
            # the maxima over blocks of particles, then over the blocks: three atomics per
            # block, not per particle (the same maxima)
            for k in range(3):
                scalars[k] = 0.0
            for b in range(n_blocks):
                moved, speed, accel = 0.0, 0.0, 0.0
                for p in range(b * block, ti.min(n, (b + 1) * block)):
                    moved = ti.max(moved, (x[p] - x_build[p]).norm_sqr())
                    speed = ti.max(speed, v[p].norm())
                    accel = ti.max(accel, f[p].norm() * inv_mass[p])
                ti.atomic_max(scalars[0], moved)
                ti.atomic_max(scalars[1], speed)
                ti.atomic_max(scalars[2], accel)

        self._rebuild, self._measure = rebuild, measure
        self.separation = separation

    def clear(self):
        """Forget the list and every contact history (a reset)."""
        self.count.fill(0)
        self.hist.fill(0.0)
        self.built = False

    def rebuild(self):
        clock = time.perf_counter()
        self._rebuild()
        overflow = int(self.scalars[3])
        if overflow:
            raise NeighbourListFull(
                f"a particle has {overflow} contact neighbours within the skin, more than "
                f"max_partners = {self.m}: raise max_partners or lower the skin ({self.skin} m)")
        ti.sync()
        if self.rebuilds == 0 and self.first_build_seconds == 0.0:
            self.first_build_seconds = time.perf_counter() - clock  # with the compile
        else:
            self.rebuild_seconds += time.perf_counter() - clock
            self.rebuilds += 1
        self.built = True

    def steps_allowed(self, n: int, dt: float, extra_accel: float = 0.0) -> int:
        """Rebuild if the next step could take a particle past half the skin; the number of
        steps (1..min(n, max_steps)) the next launch may run."""
        if not self.built:
            self.rebuild()
        self._measure()
        measured = self.scalars.to_numpy()  # one read of the three maxima
        moved = math.sqrt(max(float(measured[0]), 0.0))
        speed, accel = float(measured[1]), float(measured[2]) + extra_accel

        def reach(k):  # the most a particle can move in k steps at this speed and acceleration
            return speed * k * dt + 0.5 * accel * (k * dt) ** 2

        half = 0.5 * self.skin
        if moved + 2.0 * reach(1) >= half:
            self.rebuild()
            moved = 0.0
        steps = max(1, min(n, self.max_steps))
        while steps > 1 and moved + 2.0 * reach(steps) >= half:
            steps //= 2
        return steps
