"""Instability detection and read-outs: kinetic energy, non-finite state, bonds of zero
length, and the bonds' present forces (from their histories, nothing advanced)."""


import math

import numpy as np
import taichi as ti

from tibpm.engine.bond_loop import pack
from tibpm.engine.kinematics import dot, inverse_length, lv, scale, sub


#: below this many particles and bonds together :meth:`Diagnostics.probe` runs on one thread
SERIAL_PROBE_BELOW = 20000


class InstabilityError(RuntimeError):
    """The run went unstable: non-finite state, kinetic energy growing without bound, or a
    bond of zero length. ``bond`` names the bond when one is to blame."""

    def __init__(self, step: int, time: float, dt: float, dt_estimate: float, reason: str,
                 bond: int | None = None):
        self.step, self.time, self.dt, self.dt_estimate = step, time, dt, dt_estimate
        self.bond = bond
        super().__init__(
            f"unstable at step {step} (t = {time:.6g} s): {reason}; time step Δt = {dt:.4g} s, "
            f"stable estimate {dt_estimate:.4g} s (Δt/estimate = {dt / dt_estimate:.3g}). "
            f"Lower time.safety_factor or raise the mass scaling.")


class Diagnostics:
    """Kernels over the particles and bonds of a built simulation (``kit`` its namespace).
    intact: the bonds' intact flags (B,) i32 of a breakage term (0: broken), or None; a broken
    bond reads zero force and is not checked for zero length."""

    def __init__(self, kit, intact=None):
        state, nb = kit.state, kit.n_bonds
        x, v, w, inv_mass, inv_inertia = state.x, state.v, state.w, state.inv_mass, state.inv_inertia
        rot, is_free = state.rotation, kit.updates["is_free"]
        ends, geometry = kit.access[0], kit.access[1]
        model, hist, box, space = kit.model, kit.hist, kit.box, kit.model.space
        self.scalars = scalars = ti.field(ti.f64, 4)
        self.first_bad = first_bad = ti.field(ti.i32, ())
        self.n_bonds = nb
        size = model.layout.size
        breaks = intact is not None

        @ti.func
        def add_particle(p, acc: ti.template()):
            # a free particle's kinetic energy into acc[0], its speed's maximum into acc[1],
            # a non-finite energy counted in acc[2]
            ke = 0.5 * v[p].norm_sqr() / inv_mass[p]
            if ti.static(rot):
                ke += 0.5 * w[p].norm_sqr() / inv_inertia[p]
            acc[0] += ke
            ti.atomic_max(acc[1], v[p].norm())
            if not (ke >= 0.0 and ke < 1e300):
                acc[2] += 1.0

        @ti.func
        def bond_vector(b):
            # x_j − x_i of bond b (its minimum image), a list of 3
            i, j = ends(b)
            box_v = [box[None][a] for a in ti.static(range(3))]
            return space.minimum_image([x[j][c] - x[i][c] for c in ti.static(range(3))], box_v)

        @ti.func
        def is_intact(b):
            ok = True
            if ti.static(breaks):
                ok = intact[b] != 0
            return ok

        @ti.kernel
        def particles():
            for k in range(4):
                scalars[k] = 0.0
            for p in x:
                if is_free(p):
                    add_particle(p, scalars)

        @ti.kernel
        def zero_length():
            # the first bond whose length is zero, nb if none
            first_bad[None] = nb
            for b in range(nb):
                if is_intact(b):
                    d = bond_vector(b)
                    dist = ti.sqrt(dot(d, d))
                    if dist == 0.0:
                        ti.atomic_min(first_bad[None], b)

        @ti.kernel
        def readout(force: ti.types.ndarray(), torque_i: ti.types.ndarray(),
                    torque_j: ti.types.ndarray(), normal: ti.types.ndarray()):
            for b in range(nb):
                normal[b] = 0.0
                for c in ti.static(range(3)):
                    force[b, c] = 0.0
                    torque_i[b, c] = 0.0
                    torque_j[b, c] = 0.0
                if not is_intact(b):
                    continue
                i, j = ends(b)
                box_v = [box[None][a] for a in ti.static(range(3))]
                d = space.minimum_image(sub([x[j][c] for c in ti.static(range(3))],
                                            [x[i][c] for c in ti.static(range(3))]), box_v)
                n = scale(inverse_length(lv(ti.sqrt(dot(d, d)))), d)
                g = geometry(b)
                out = model.stress_readout([pack([hist[b, k]]) for k in ti.static(range(size))],
                                           [g[k] for k in ti.static(range(4))], n)
                normal[b] = out["normal"]
                for c in ti.static(range(3)):
                    force[b, c] = out["force"][c]
                    torque_i[b, c] = out["torque_i"][c]
                    torque_j[b, c] = out["torque_j"][c]

        f, group, g_force = state.f, state.group, kit.g_force
        n_groups, n_p = g_force.shape[0], kit.n_particles
        #: a small sample probes on the launching thread alone (no thread-pool hand-off)
        serial = nb + n_p < SERIAL_PROBE_BELOW
        sums = ti.field(ti.f64, 3)

        @ti.kernel
        def probe(out: ti.types.ndarray()):
            # one launch for a stability check and a sample, written into ``out``: kinetic
            # energy, largest speed, non-finite count, first bond of zero length (nb if none),
            # then the group force sums (n_groups × 3; in particle order on one thread)
            ti.loop_config(serialize=True)
            for k in range(4 + 3 * n_groups):
                out[k] = 0.0
            first_bad[None] = nb
            for k in ti.static(range(3)):
                sums[k] = 0.0
            ti.loop_config(serialize=serial)
            for p in range(n_p):
                if is_free(p):
                    add_particle(p, sums)
            ti.loop_config(serialize=serial)
            for b in range(nb):
                if is_intact(b):
                    d = bond_vector(b)
                    if ti.sqrt(dot(d, d)) == 0.0:
                        ti.atomic_min(first_bad[None], b)
            ti.loop_config(serialize=True)
            for gi in range(n_groups):
                g_force[gi] = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
            ti.loop_config(serialize=True)
            for p in range(n_p):
                g_force[group[p]] += f[p]
            ti.loop_config(serialize=True)
            for k in range(1):
                for c in ti.static(range(3)):
                    out[c] = sums[c]
                out[3] = ti.cast(first_bad[None], ti.f64)
                for gi in range(n_groups):
                    for c in ti.static(range(3)):
                        out[4 + 3 * gi + c] = g_force[gi][c]

        self._particles, self._zero_length, self._readout = particles, zero_length, readout
        self._probe, self.n_groups = probe, n_groups

    def probe(self) -> tuple:
        """One launch and one read: (first zero-length bond or None, the particle summary of
        :meth:`particle_summary`, the group force sums (n_groups, 3) N)."""
        s = np.zeros(4 + 3 * self.n_groups)
        self._probe(s)
        bad = int(s[3])
        return (None if bad >= self.n_bonds else bad,
                {"kinetic_energy": float(s[0]), "max_speed": float(s[1]),
                 "non_finite": int(s[2])}, s[4:].reshape(self.n_groups, 3))

    def particle_summary(self) -> dict:
        """Kinetic energy (J) and largest speed (m/s) of the free particles, non-finite count."""
        self._particles()
        s = self.scalars.to_numpy()
        return {"kinetic_energy": float(s[0]), "max_speed": float(s[1]),
                "non_finite": int(s[2])}

    def first_zero_length_bond(self) -> int | None:
        if self.n_bonds == 0:
            return None
        self._zero_length()
        b = int(self.first_bad[None])
        return None if b >= self.n_bonds else b

    def bond_forces(self) -> dict:
        """The bonds' present forces: force on i (B, 3) N (j gets minus), torques on i and on
        j (B, 3) N·m, normal force (B,) N, positive in tension."""
        nb = self.n_bonds
        out = {"force": np.zeros((nb, 3)), "torque_i": np.zeros((nb, 3)),
               "torque_j": np.zeros((nb, 3)), "normal": np.zeros(nb)}
        if nb:
            self._readout(out["force"], out["torque_i"], out["torque_j"], out["normal"])
        return out


def check_stability(sim, diag, ke_ref, dt_estimate, growth_limit, probed=None):
    """Raise :class:`InstabilityError` on a zero-length bond, non-finite state or kinetic
    energy growth beyond ``growth_limit`` × ``ke_ref``; return the updated reference.
    probed: what :meth:`Diagnostics.probe` gave at this state (None: read it now)."""
    bad, d, _ = probed if probed is not None else diag.probe()
    if bad is not None:
        i, j = int(sim.system.bond_i[bad]), int(sim.system.bond_j[bad])
        raise InstabilityError(sim.step_count, sim.time, sim.dt, dt_estimate,
                               f"bond {bad} (particles {i} and {j}) has zero length: its "
                               "direction, and so its force, is undefined", bond=bad)
    ke = d["kinetic_energy"]
    if d["non_finite"] or not math.isfinite(ke):
        raise InstabilityError(sim.step_count, sim.time, sim.dt, dt_estimate,
                               "non-finite particle state")
    if ke_ref is None:
        return max(ke, 1e-300)
    if ke > growth_limit * ke_ref and ke > 1e-30:
        raise InstabilityError(sim.step_count, sim.time, sim.dt, dt_estimate,
                               f"kinetic energy grew from {ke_ref:.3g} J to {ke:.3g} J")
    return max(ke_ref, min(ke, ke_ref * 10.0))
