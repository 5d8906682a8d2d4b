"""The :class:`Simulation` facade: builds the fields and kernels of one bonded sample with the
force terms it is given, and steps it."""


import time

import numpy as np
import taichi as ti

from tibpm.engine import bond_loop
from tibpm.engine import diagnostics
from tibpm.engine import integrator
from tibpm.engine.step_paths import serial_pool as paths
from tibpm.engine.step_paths import spin
from tibpm.engine.step_paths import domain_step
from tibpm.engine.step_paths.choice import PathTimer, choose_paths
from tibpm.engine.fields import Uploader
from tibpm.engine.kernel_kit import KernelKit
from tibpm.engine.kinematics import BondModel
from tibpm.engine.layout import BondStorage, HistoryLayout
from tibpm.engine.motion import Motion
from tibpm.engine.space import Space
from tibpm.engine.state import ParticleState
from tibpm.engine.prescribed import PrescribedMotion
from tibpm.engine.terms import ForceTerm
from tibpm.engine.tuning import Tuning
from tibpm.laws.params import plain

InstabilityError = diagnostics.InstabilityError


class Simulation:
    """One bonded sample on Taichi.

    system: the sample (:class:`tibpm.sample.system.BondedSystem`). law: a bond law. dt: time step (s).
    alpha: tangential factor α (every k, μ of the shear and twist channels times α).
    tangential, moments: the shear force and the bending/twisting moments on. motions:
    ``{group: Motion}`` makes those groups prescribed (groups 1..G−1). space: the box and its
    periodic axes (:class:`~tibpm.engine.space.Space`, or a deforming periodic cell
    :class:`~tibpm.engine.cell.DeformingCell`); None: the system's box and periodic flags.
    terms: further force terms (:mod:`tibpm.engine.terms`), e.g. ``[Gravity()]``. accumulate: "domains" (CPU default),
    "gather" or "atomic" (GPU default; forced by a pair-loop term); they give the same motion to
    rounding. tuning: a :class:`Tuning` (code choices only). spin: allow the spin-barrier path
    in the gather mode (None: below ``tuning.spin_below`` bonds).
    """

    def __init__(self, system, law, dt: float, *, alpha: float = 1.0, tangential: bool = True,
                 moments: bool = False, motions=None, space: Space | None = None, terms=(),
                 tuning: Tuning | None = None,
                 accumulate: str | None = None, hist_layout: str = "auto",
                 spin: bool | None = None, serial_below: int = 4000,
                 atomic_accumulate: bool | None = None):
        from tibpm.runtime import taichi_info

        self.system, self.law, self.alpha = system, law, float(alpha)
        self.tangential, self.moments = bool(tangential), bool(moments)
        self.tuning = tuning = tuning or Tuning()
        if accumulate is None and atomic_accumulate is not None:
            accumulate = "atomic" if atomic_accumulate else "gather"
        self._on_cpu = taichi_info().get("arch", "x64") in ("x64", "arm64", "cpu")
        threads = int(getattr(ti.lang.impl.current_cfg(), "cpu_max_num_threads", 1) or 1)
        motions = {int(g): m for g, m in dict(motions or {}).items()}
        self.n_groups = int(max(system.group.max(initial=0), max(motions, default=0)) + 1)
        self.prescribed = PrescribedMotion(motions, self.n_groups) if motions else None
        self.space = space if space is not None else Space()
        self.terms = list(terms)
        rotation = self.tangential or self.moments or any(t.needs_rotation for t in self.terms)
        self.layout = HistoryLayout.of(law.history_per_channel, self.tangential, self.moments)
        self.history_size = self.layout.size
        pair_terms = [t for t in self.terms if t.pair_loop]
        choice = choose_paths(system, self.history_size, self._on_cpu, threads, tuning,
                              accumulate=accumulate, hist_layout=hist_layout,
                              serial_below=serial_below, pair_loop=bool(pair_terms),
                              step_begin=self.space.deforms)
        self.accumulate, self.serial, self.hist_layout = choice.mode, choice.serial, choice.hist_order
        self.simd, self.domain_plan = choice.simd, choice.domain_plan
        self.bond_blocks = self.simd > 1 and tuning.bond_blocks
        self.particles = ParticleState(system, rotation)
        self._allocate_bonds()
        self.space.bind(system)
        self.box = self.space.box
        first = sorted(self.terms, key=lambda t: not t.edits_bonds)  # breakage before contacts
        if self.prescribed is not None:
            self.prescribed.allocate()
        for term in first:
            term.allocate(self)
        self.g_force = ti.Vector.field(3, ti.f64, self.n_groups)
        self.coef = ti.field(ti.f64, len(law.coefficients(dt)))
        self.set_masses(system.mass, system.inertia)
        self.set_dt(dt)
        if spin is None:
            spin = tuning.spin_threads and system.n_bonds < tuning.spin_below
        want_spin = ((bool(spin) or self.accumulate == "domains") and self._on_cpu
                     and threads >= 2 and not self.serial and not pair_terms
                     and not self.space.deforms)
        self.n_tasks = threads if want_spin else 1
        self._sync = ti.field(ti.i64, 40)
        self._sync_err = ti.field(ti.i32, ())
        self._build(pair_terms)
        self.spin_ok = False
        if want_spin:
            self._sync.fill(0)
            self._sync_err[None] = 0
            self.kit.probe(1 << 27)
            self.spin_ok = self._sync_err[None] == 0
            self._sync.fill(0)
            self._sync_err[None] = 0
        self._barriers = self._phases = 0
        self._probed_forces = None   # group forces read by run()'s last check, for its sample
        self._timer = PathTimer(tuning.spin_explore)
        self.reset()

    # ----------------------------------------------------------------- building
    def _allocate_bonds(self):
        system, nb = self.system, self.system.n_bonds
        self.storage = storage = BondStorage(nb, self.bond_blocks)
        self.bond_ij = storage.array(ti.i32, 2)
        # (rest length L, bond radius R_b, r_i / (r_i + r_j), A / L = π R_b² / L)
        self.bond_geom = storage.array(ti.f64, 4)
        self.hist = storage.history(self.history_size, self.hist_layout)
        r_i, r_j = system.radius[system.bond_i], system.radius[system.bond_j]
        # one launch (Uploader) for both bond arrays, where the first from_numpy was: Taichi
        # puts the fields made since the last launch in one SNode tree, and the trees the
        # step kernels see are those they saw (another grouping can change their last bits)
        if nb or storage.blocks:
            Uploader([self.bond_ij, self.bond_geom]).load([
                storage.padded(self.bond_ij, np.stack([system.bond_i, system.bond_j],
                                                      1).astype(np.int32)),
                storage.padded(self.bond_geom, np.stack(
                    [system.rest_length, system.bond_radius, r_i / (r_i + r_j),
                     np.pi * system.bond_radius ** 2 / system.rest_length], 1))])
        rot = self.particles.rotation
        self.gather = None
        if self.accumulate == "gather":
            layout = ti.Layout.SOA if self.hist_layout == "channel" else ti.Layout.AOS
            self.gather = bond_loop.Gather(system, storage, rot, layout)
        self.domain_fields = None
        if self.accumulate == "domains":
            plan = self.domain_plan
            uploads = []

            def index_field(values, width=1):
                fld = (ti.field(ti.i32, max(1, len(values))) if width == 1 else
                       ti.Vector.field(width, ti.i32, max(1, len(values))))
                if len(values):
                    uploads.append((fld, np.asarray(values, np.int32)))
                return fld

            slots = max(1, plan.n_slots)
            self.domain_fields = {
                "domain_chunks": index_field(plan.domain_chunks),
                "done_start": index_field(plan.done_start), "done": index_field(plan.done),
                "halo": index_field(plan.halo), "halo_start": index_field(plan.halo_start),
                "cross_code": index_field(plan.cross_code),
                "cross_slots": index_field(plan.cross_slots, 2)}
            # the index arrays in one launch (their i32 fields share a tree now, one each
            # before); the crossing buffers after it, in the tree of the fields that follow
            # them, as before
            if uploads:
                Uploader([fld for fld, _ in uploads]).load([v for _, v in uploads])
            self.domain_fields.update(
                cross_f=ti.Vector.field(3, ti.f64, slots),
                cross_t=ti.Vector.field(3, ti.f64, slots) if rot else None)

    def _build(self, pair_terms):
        system, state = self.system, self.particles
        self.model = model = BondModel(self.law, self.layout, self.alpha, self.tangential,
                                       self.moments, self.space)
        batch = int(self.tuning.batch) if self._on_cpu else 1  # GPU: a bond per thread
        if self.simd > 1:
            batch = self.simd
        access = bond_loop.build_bond_access(self.bond_blocks, self.bond_ij, self.bond_geom)
        sw = self.domain_fields
        deliver = bond_loop.build_delivery(
            self.accumulate, state, state.rotation, access[3], self.gather,
            (sw["cross_code"], sw["cross_slots"], sw["cross_f"], sw["cross_t"]) if sw else None)
        filters = [t.bond_filter(self, access[1]) for t in self.terms if t.edits_bonds]
        bond_batch, bond_one = bond_loop.build_bond_loop(
            model, state, self.hist, self.coef, self.box, access, deliver, self.simd,
            batch, system.n_bonds, filters)
        if self.prescribed is not None:
            self.prescribed.build(self)
        forces = [fn for fn in (t.particle_force(self) for t in [self.space] + self.terms)
                  if fn is not None]
        pair_loops = [(t.pair_force(self), t.pair_count()) for t in pair_terms]
        # the space's step beginning (a deforming cell at t_new) runs before the terms'
        step_begins = [fn for fn in (t.step_begin(self) for t in [self.space] + pair_terms)
                       if fn is not None]
        filters = [fn for fn in (t.force_filter(self) for t in self.terms) if fn is not None]
        updates = integrator.build_particle_updates(state, forces, self.prescribed,
                                                    self.gather, access[2], filters)
        kit = KernelKit(state=state, model=model, hist=self.hist, box=self.box,
                        mode=self.accumulate, tuning=self.tuning, batch=batch,
                        n_particles=system.n_particles, n_bonds=system.n_bonds,
                        n_batches=-(-system.n_bonds // batch), g_force=self.g_force,
                        sync=self._sync, sync_err=self._sync_err, n_tasks=self.n_tasks,
                        domain_plan=self.domain_plan, domain_fields=self.domain_fields,
                        access=access, deliver=deliver, bond_batch=bond_batch,
                        bond_one=bond_one, pair_terms=pair_loops, step_begins=step_begins,
                        updates=updates)
        paths.build_particle_phases(kit)
        paths.build_forces_loop(kit)
        paths.build_pool(kit)
        paths.build_serial(kit)
        paths.build_utilities(kit)
        spin.build_sync(kit)
        spin.build_spin_step(kit)
        if self.accumulate == "domains":
            domain_step.build_domain_step(kit)
        self.kit = kit
        self.diag = diagnostics.Diagnostics(kit, getattr(self, "bond_intact", None))
        self._launch_hooks = [t for t in self.terms if type(t).before_launch
                              is not ForceTerm.before_launch]
        self._init_axis_kernel = self._build_init_axis(kit) if model.rotation else None

    def _build_init_axis(self, kit):
        from tibpm.engine.kinematics import dot

        ends, hist, box, x = kit.access[0], self.hist, self.box, self.particles.x
        off, off_fr = self.layout.axis, self.layout.frame
        space, nb = self.space, self.system.n_bonds

        @ti.kernel
        def init_axis():
            # the bond axes of the present positions into the history (no bond force yet), and
            # a first frame vector t1: the axis crossed with the Cartesian axis most normal to it
            for b in range(nb):
                i, j = ends(b)
                box_v = [box[None][a] for a in ti.static(range(3))]
                d = space.minimum_image([x[j][c] - x[i][c] for c in ti.static(range(3))], box_v)
                n = ti.Vector(d) / ti.sqrt(dot(d, d))
                e = ti.Vector([0.0, 0.0, 1.0])
                if abs(n[0]) <= abs(n[1]) and abs(n[0]) <= abs(n[2]):
                    e = ti.Vector([1.0, 0.0, 0.0])
                elif abs(n[1]) <= abs(n[2]):
                    e = ti.Vector([0.0, 1.0, 0.0])
                t1 = n.cross(e).normalized()
                for c in ti.static(range(3)):
                    hist[b, off + c] = n[c]
                    hist[b, off_fr + c] = t1[c]

        return init_axis

    def compute_forces(self):
        """The forces of the present state (nothing moved; histories advanced by Δt)."""
        self._steps_allowed(1)
        self._probed_forces = None
        self.kit.compute_forces(self.dt, self.time)

    def term_stable_dt(self) -> float:
        """The smallest limit on Δt (s) of the force terms (contacts, walls), inf if none."""
        limits = [t.stable_dt(self) for t in self.terms]
        return min([float(x) for x in limits if x is not None], default=float("inf"))

    def _steps_allowed(self, n: int) -> int:
        for term in self._launch_hooks:
            n = max(1, min(n, int(term.before_launch(self, n))))
        return n

    # ----------------------------------------------------------------- parameters
    @property
    def x(self):
        return self.particles.x

    @property
    def v(self):
        return self.particles.v

    @property
    def w(self):
        return self.particles.w

    @property
    def f(self):
        return self.particles.f

    @property
    def motions(self) -> dict:
        return dict(self.prescribed.motions) if self.prescribed else {}

    def set_masses(self, mass, inertia):
        """Masses (N,) kg and moments of inertia (N,) kg·m² (prescribed groups ignore them)."""
        self.particles.set_masses(mass, inertia)
        self.mass, self.inertia = self.particles.mass, self.particles.inertia

    def set_dt(self, dt: float):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {plain(dt)!r}: expected a positive time step in s")
        self.dt = float(dt)
        self.coef.from_numpy(np.asarray(self.law.coefficients(self.dt), dtype=float))

    def set_motion(self, group: int, motion: Motion, continuous: bool = True):
        """Group ``group`` follows ``motion`` from now on; ``continuous``: rebased so that the
        group continues from where it is (no snap back to its start)."""
        if self.prescribed is None:
            raise ValueError("this Simulation has no prescribed groups: pass motions= to the "
                             "constructor")
        if continuous:
            motion = motion.rebased(self.prescribed.motions.get(group), self.time)
        self.prescribed.set(group, motion)

    def reset(self):
        """Back to the reference configuration at rest, t = 0, all bond history zero (motions
        lose the offsets of earlier changes)."""
        self.step_count, self.time = 0, 0.0
        self._probed_forces = None
        self.particles.reset(also=(self.hist,))   # the histories zero in the same launch
        for term in [self.space] + self.terms:
            term.reset(self)
        if self.prescribed is not None:
            from dataclasses import replace

            for g, m in list(self.prescribed.motions.items()):
                self.prescribed.set(g, replace(m, offset=(0.0, 0.0, 0.0)))
        self.kit.place_all(0.0)
        if self._init_axis_kernel is not None:
            self._init_axis_kernel()

    # ----------------------------------------------------------------- stepping
    def step(self, n: int = 1):
        """Advance ``n`` steps of Δt: serially on one thread for small samples, else all n
        steps in one launch on all threads (domains), or in the gather mode spin threads or the
        thread pool, whichever measured faster; on a GPU a launch per step."""
        n = int(n)
        while n > 0:  # launches as long as the terms allow (a neighbour list's skin)
            m = self._steps_allowed(n) if self._launch_hooks else n
            self._launch(m)
            n -= m

    def _launch(self, n: int):
        self._probed_forces = None
        kit, dt, t0 = self.kit, self.dt, self.time
        domains = self.accumulate == "domains"
        path = self._timer.choose() if (self.spin_ok and not self.serial and not domains) else None
        clock = time.perf_counter()
        if self.serial or (domains and not self.spin_ok):
            kit.step_serial(dt, t0, n)
        elif domains:
            kit.step_domains(dt, t0, n, self._barriers, self._phases)
            self._barriers += 1 + 2 * n
            self._phases += 1 + 2 * n
            self._check_barriers()
        elif path == "spin":
            kit.step_spin(dt, t0, n, 0, self._barriers, self._phases)
            self._barriers += 2 * n
            self._phases += 2 * n + 1
            self._check_barriers()
        else:
            for k in range(1, n + 1):
                kit.step_open(dt, t0 + k * dt, 0 if k == 1 else 1)
            kit.close_step(dt)
        if path is not None:  # CPU kernels return when done: the wall time is the step's
            self._timer.record(path, (time.perf_counter() - clock) / n)
        self.step_count += n
        self.time = t0 + n * dt

    def _check_barriers(self):
        if int(self._sync[32]) >= 1 << 50:
            raise RuntimeError("step kernel: a thread waited too long at a barrier (are all "
                               "CPU threads running?); construct with accumulate='gather', "
                               "spin=False")

    def run(self, n_steps: int, every: int, on_sample=None, check_every: int = 50,
            dt_estimate=None, growth_limit: float = 1e8, ke_reference: float | None = None):
        """Advance ``n_steps``, calling ``on_sample(sim)`` every ``every`` steps (and at the
        end), and checking stability every ``check_every`` steps: raises
        :class:`InstabilityError` on a bond of zero length, non-finite state, or kinetic energy
        growing by more than ``growth_limit`` over the largest value of the first checks.
        ``dt_estimate`` (s, for the message): default the smaller of Δt and the terms' limit.
        ke_reference (J): the growth check's reference that an earlier run of the same
        motion returned (a run in batches goes on with it); None: set by the first check.
        Returns the reference (J) at the end."""
        dt_estimate = dt_estimate or min(self.dt, self.term_stable_dt())
        done, ke_ref, next_sample = 0, ke_reference, every
        check_every = max(1, check_every)
        next_check = min(check_every, every)   # the first check early: it sets the reference
        while done < n_steps:
            chunk = min(next_check - done, n_steps - done, next_sample - done)
            self.step(chunk)
            done += chunk
            probed = None
            if done == next_check or done == n_steps:   # not at every sample: a check costs
                probed = self.diag.probe()   # the check and the sample's group forces at once
                ke_ref = diagnostics.check_stability(self, self.diag, ke_ref, dt_estimate,
                                                     growth_limit, probed)
                next_check = done + check_every
            if done == next_sample or done == n_steps:
                if on_sample is not None:
                    self._probed_forces = None if probed is None else probed[2]
                    try:
                        on_sample(self)
                    finally:
                        self._probed_forces = None
                next_sample += every
        return ke_ref

    # ----------------------------------------------------------------- read-outs
    def group_forces(self) -> np.ndarray:
        """(n_groups, 3) N: the sum of bond forces on each group's particles at the last step
        (for a prescribed group, minus the force its drive exerts on the sample). Inside
        :meth:`run`'s ``on_sample`` after a stability check, the sums that check read."""
        if self._probed_forces is not None:
            return self._probed_forces.copy()
        self.kit.sum_group_forces()
        return self.g_force.to_numpy()

    def diagnostics(self) -> dict:
        """Kinetic energy (J) and largest speed (m/s) of the free particles, non-finite count."""
        return self.diag.particle_summary()

    def bond_forces(self) -> dict:
        """The bonds' present forces from their histories: ``force`` on i (B, 3) N (j gets
        minus), ``torque_i``, ``torque_j`` (B, 3) N·m, ``normal`` (B,) N, positive in tension."""
        return self.diag.bond_forces()

    def bond_normal_force(self) -> np.ndarray:
        """(B,) N: the normal force of every bond, positive in tension."""
        return self.diag.bond_forces()["normal"]

    def history_vectors(self, channel: str) -> np.ndarray:
        """(B, hpc, 3): the history vectors of vector channel ``channel`` ("tangential" or
        "bending") in the lab frame, from their components in the bond frame."""
        t1, t2, slots = self._frames(channel)
        return slots[..., :1] * t1[:, None] + slots[..., 1:] * t2[:, None]

    def set_history_vectors(self, channel: str, vectors: np.ndarray):
        """Write the history vectors of ``channel`` from lab-frame ``vectors`` (B, hpc, 3), or
        (B, 3) for every slot alike; their parts along the bond axes are dropped."""
        t1, t2, slots = self._frames(channel)
        vec = np.broadcast_to(np.asarray(vectors, float).reshape(len(t1), -1, 3), slots.shape[:2] + (3,))
        hist = self.hist.to_numpy()
        off, nb, hpc = self.layout[channel], len(t1), self.layout.hpc
        comps = np.stack([np.einsum("bhc,bc->bh", vec, t) for t in (t1, t2)], -1)
        hist[:nb, off:off + 2 * hpc] = comps.reshape(nb, 2 * hpc)
        self.hist.from_numpy(hist)

    def _frames(self, channel):
        if channel not in ("tangential", "bending") or not self.layout.as_dict().get(channel):
            raise ValueError(f"channel {channel!r} is not a vector channel of this simulation "
                             f"(on: {sorted(self.layout.as_dict())})")
        nb, lay, hist = self.system.n_bonds, self.layout, self.hist.to_numpy()
        axis, t1 = hist[:nb, lay.axis:lay.axis + 3], hist[:nb, lay.frame:lay.frame + 3]
        off = lay[channel]
        return t1, np.cross(axis, t1), hist[:nb, off:off + 2 * lay.hpc].reshape(nb, lay.hpc, 2)

    def state(self) -> dict:
        """Copies of the particle state: position, velocity, force (N, 3), and with rotation
        angular_velocity and torque (N, 3)."""
        return self.particles.to_numpy()

    def bytes_per_bond(self) -> int:
        """Bytes of per-bond state: indices, geometry and law history (f64), and in gather mode
        the per-bond force (and torque) buffers and the two CSR entries (i32)."""
        size = 2 * 4 + 4 * 8 + 8 * self.history_size
        if self.accumulate == "gather":
            size += 8 * (9 if self.particles.rotation else 3) + 2 * 4
        if self.accumulate == "domains":
            size += 4  # the crossing code
        return size

    # ----------------------------------------------------------------- checkpoints
    def save(self, path, extra: dict | None = None, arrays: dict | None = None):
        """Write a checkpoint of the whole state to ``path`` (``.npz``, atomically; format:
        :mod:`tibpm.engine.checkpoint`); ``extra`` (JSON-able) and ``arrays`` come back from
        :meth:`restore`. Returns the path."""
        from tibpm.engine import checkpoint

        return checkpoint.save(self, path, extra, arrays)

    def restore(self, path) -> dict:
        """Load the checkpoint at ``path`` into this simulation (built as the saved one was);
        returns its meta (``extra``, ``arrays``, time, step, versions)."""
        from tibpm.engine import checkpoint

        self._probed_forces = None
        return checkpoint.restore(self, path)

    @classmethod
    def load(cls, path, *args, **kwargs) -> "Simulation":
        """A Simulation built from ``args``, ``kwargs`` (as the saved one was) and set to the
        checkpoint at ``path``: it goes on where the saved run stopped."""
        sim = cls(*args, **kwargs)
        sim.restore(path)
        return sim

    def describe_terms(self) -> list[str]:
        """The force terms compiled into the step kernels, in words."""
        from tibpm.engine.catalog import compiled_terms

        groups = self.prescribed.motions if self.prescribed else ()
        return compiled_terms(self.law, self.alpha, self.tangential, self.moments, groups,
                              self.terms, self.space.periodic, self.space,
                              bonds=self.system.n_bonds > 0)
