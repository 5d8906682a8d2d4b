"""The bond loop: load W bonds' state (W = 1, or the SIMD width), run the one-bond kinematics
of :mod:`tibpm.engine.kinematics` on them, store the history, and hand the forces to the
particles in the accumulation mode of the step path:

- "domains": added straight into the particle sums, except the ends that belong to a later domain
  of the domains step, which go to their crossing slots (:mod:`tibpm.engine.step_paths.domain_plan`);
- "gather": into the bond's force and torque buffers, summed per particle over a CSR list of
  its bonds by :func:`Gather.gathered`;
- "atomic": added atomically (GPU default, and every path with a pair-loop term).
"""


import numpy as np
import taichi as ti

vec = ti.types.vector(3, ti.f64)


def pack(values):
    """One value (W = 1) or a W-vector of the lanes' values (called at compile time inside a
    kernel, where a vector is built by ``make_matrix``, as the kernel's ``ti.Vector`` is)."""
    from taichi.lang.matrix import make_matrix

    return values[0] if len(values) == 1 else make_matrix(list(values), dt=ti.f64)


def lane(value, l, width):
    """Lane l of a W-vector (the value itself when W = 1)."""
    from taichi.lang import impl

    return value if width == 1 else impl.subscript(None, value, l)


class Gather:
    """Per-bond force buffers and each particle's CSR list of bond ends (entry 2b for the i
    end, 2b + 1 for the j end)."""

    def __init__(self, system, storage, rotation: bool, layout=ti.Layout.AOS):
        nb, n = system.n_bonds, system.n_particles
        self.force = storage.array(ti.f64, 3, layout)  # force on i (j gets minus)
        self.torque_i = storage.array(ti.f64, 3, layout) if rotation else None
        self.torque_j = storage.array(ti.f64, 3, layout) if rotation else None
        ends = np.concatenate([system.bond_i, system.bond_j])
        code = np.concatenate([2 * np.arange(nb), 2 * np.arange(nb) + 1])
        order = np.argsort(ends, kind="stable")
        start = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(ends, minlength=n), out=start[1:])
        self.adj_start = ti.field(ti.i32, n + 1)
        self.adj = ti.field(ti.i32, max(1, 2 * nb))
        self.adj_start.from_numpy(start.astype(np.int32))
        if nb:
            self.adj.from_numpy(code[order].astype(np.int32))


def build_bond_access(blocks: bool, bond_ij, bond_geom):
    """Taichi functions reading the bond arrays: ends(b) -> (i, j), geometry(b) -> 4-vector,
    load3/store3(buf, b) of a 3-vector buffer, in either storage order."""

    @ti.func
    def ends(b):
        i, j = 0, 0
        if ti.static(blocks):
            i, j = bond_ij[b, 0], bond_ij[b, 1]
        else:
            i, j = bond_ij[b][0], bond_ij[b][1]
        return i, j

    @ti.func
    def geometry(b):
        g = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=ti.f64)
        if ti.static(blocks):
            g = ti.Vector([bond_geom[b, k] for k in ti.static(range(4))], dt=ti.f64)
        else:
            g = bond_geom[b]
        return g

    @ti.func
    def load3(buf: ti.template(), b):
        r = vec(0.0, 0.0, 0.0)
        if ti.static(blocks):
            r = vec(buf[b, 0], buf[b, 1], buf[b, 2])
        else:
            r = buf[b]
        return r

    @ti.func
    def store3(buf: ti.template(), b, value):
        if ti.static(blocks):
            for c in ti.static(range(3)):
                buf[b, c] = value[c]
        else:
            buf[b] = value

    return ends, geometry, load3, store3


def build_delivery(mode: str, state, rotation: bool, store3, gather=None, domain_fields=None):
    """deliver(b, i, j, force_i, torque_i, torque_j, crossing): a bond's force on i (minus it
    on j) and torques to the particles, in accumulation ``mode``."""
    f, torque = state.f, state.torque
    cross_code, cross_slots, cross_f, cross_t = domain_fields or (None, None, None, None)

    @ti.func
    def straight(p, force, torq, slot):
        if slot < 0:
            f[p] = f[p] + force
            if ti.static(rotation):
                torque[p] = torque[p] + torq
        else:
            cross_f[slot] = force
            if ti.static(rotation):
                cross_t[slot] = torq

    @ti.func
    def deliver(b, i, j, force_i, torque_i, torque_j, crossing: ti.template()):
        if ti.static(mode == "gather"):
            store3(gather.force, b, force_i)
            if ti.static(rotation):
                store3(gather.torque_i, b, torque_i)
                store3(gather.torque_j, b, torque_j)
        elif ti.static(mode == "domains"):
            slot_i, slot_j = -1, -1
            if ti.static(crossing):
                code = cross_code[b]
                if code >= 0:
                    slot_i, slot_j = cross_slots[code][0], cross_slots[code][1]
            straight(i, force_i, torque_i, slot_i)
            straight(j, -force_i, torque_j, slot_j)
        else:
            f[i] += force_i
            f[j] -= force_i
            if ti.static(rotation):
                torque[i] += torque_i
                torque[j] += torque_j

    return deliver


def lane_vec(v3, l, width):
    """Lane l of a 3-vector of W-vectors, as a Taichi 3-vector."""
    from taichi.lang.matrix import make_matrix

    return make_matrix([lane(v3[c], l, width) for c in range(3)], dt=ti.f64)


def build_bond_loop(model, state, hist, coef, box, access, deliver, width: int, batch: int,
                    n_bonds: int, filters=()):
    """bond_batch(q, dt, crossing): the bonds of batch q (``batch`` bonds, ``width`` of them
    side by side at a time; the last batch the remainder, one by one), and
    bond_one(b, dt, crossing). filters: the terms' bond filters (breakage), applied to each
    bond's force and torques before delivery."""
    ends, geometry = access[0], access[1]
    n_coef = coef.shape[0]
    size = model.layout.size
    fields = (state.x, state.v, state.w if model.rotation else state.v)

    def side_by_side(w):
        @ti.func
        def bonds(q, dt, crossing: ti.template()):
            # bonds q*w .. q*w + w - 1: every input loaded first, the arithmetic on w-vectors,
            # every result stored last (no store between two loads the compiler cannot tell
            # apart)
            c_law = [coef[k] for k in ti.static(range(n_coef))]
            bs = [q * w + l for l in ti.static(range(w))]
            ij = [ends(bs[l]) for l in ti.static(range(w))]
            geoms = [geometry(bs[l]) for l in ti.static(range(w))]
            geom = [pack([geoms[l][k] for l in ti.static(range(w))]) for k in ti.static(range(4))]
            hist_in = [pack([hist[bs[l], k] for l in ti.static(range(w))])
                       for k in ti.static(range(size))]
            at = [[[pack([fld[ij[l][e]][c] for l in ti.static(range(w))])
                    for c in ti.static(range(3))] for fld in ti.static(fields)]
                  for e in ti.static(range(2))]
            box_v = [box[None][a] for a in ti.static(range(3))]
            hist_out, force, torque_i, torque_j = model.forces(
                at[0][0], at[1][0], at[0][1], at[1][1], at[0][2], at[1][2], hist_in, geom,
                c_law, box_v, dt)
            for l in ti.static(range(w)):
                for k in ti.static(range(size)):
                    hist[bs[l], k] = lane(hist_out[k], l, w)
            for l in ti.static(range(w)):
                f_l, ti_l, tj_l = (lane_vec(force, l, w), lane_vec(torque_i, l, w),
                                   lane_vec(torque_j, l, w))
                for k in ti.static(range(len(filters))):
                    f_l, ti_l, tj_l = filters[k](bs[l], ij[l][0], ij[l][1], f_l, ti_l, tj_l)
                deliver(bs[l], ij[l][0], ij[l][1], f_l, ti_l, tj_l, crossing)

        return bonds

    wide = side_by_side(width)
    one = side_by_side(1) if width > 1 else wide
    n_full = n_bonds // batch
    per_batch = batch // width

    @ti.func
    def bond_batch(q, dt, crossing: ti.template()):
        if q < n_full:
            for l in ti.static(range(per_batch)):
                wide(q * per_batch + l, dt, crossing)
        else:
            for b in range(n_full * batch, n_bonds):
                one(b, dt, crossing)

    return bond_batch, one
