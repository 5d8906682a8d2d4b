"""Taichi state and kernels of a bonded particle simulation.

:class:`Simulation` allocates the particle and bond fields of one :class:`BondedSystem` when it
is built (never at import) and compiles one step kernel containing only the force terms the
scene asked for: the normal bond channel always; the tangential, bending and twisting channels
and periodic minimum images only when switched on (``ti.static`` flags). Δt, plate motions and
law coefficients are kernel arguments or fields, so changing them never recompiles.

Integration is velocity Verlet for translation and rotation. Bond deformation is incremental:
the normal channel uses the change of bond length, the tangential channel the relative velocity
of the two surface points at the contact point (times Δt), the bending and twisting channels the
relative angular velocity; vector histories are turned into the new plane normal to the bond
each step: turned with the bond by the smallest rotation that takes the bond axis of the last step
(stored per bond) to the new one.
"""


import math
import time
from dataclasses import dataclass

import numpy as np
import taichi as ti

from .laws.base import BondLaw, held
from .system import BondedSystem


#: Step-kernel code choices (all on by default; switched off only to measure their gain, see
#: benchmarks/bench_bonds.py --ablate): ``fuse``: the closing half-kick of a step shares the
#: particle loop with the next step's kick and drift (two parallel loops per step, not three);
#: ``hoist_coef``: the law coefficients are read once per bond, not once per channel update;
#: ``few_div``: the geometry factor A/L and the lever-arm fraction r_i/(r_i + r_j) kept per
#: bond, so that the bond function multiplies where it divided; ``batch``: bonds per iteration
#: of the bond loop (unrolled straight-line code the compiler interleaves and partly
#: vectorises); ``lanes``: below ``lanes_below`` bonds on a CPU, all steps of a call in one
#: launch, one task per thread with spin barriers between the phases (work handed out in
#: chunks of ``p_chunk`` particles and ``b_chunk`` batches) instead of the thread pool's
#: start and wait for every parallel loop of every step (when another load shares the cores, a
#: spinning lane waits for a descheduled one: the wall time per step of both paths is kept, the
#: faster one taken, and the other timed again every ``lanes_explore`` calls); ``regs``:
#: within a call, the gathered force and torque stay in registers between the closing and the
#: opening half-kick (stored once, by the last loop); ``simd``: bonds side by side in the bond loop
#: (W = 8 lanes: every input loaded first, the arithmetic on W-vectors, every store last) when
#: the history has at most ``simd_max_history`` slots (longer ones overflow the registers);
#: ``lane_blocks``: with the SIMD lanes, the bond indices, geometry (and gather buffers) in
#: 8-bond blocks, component-major (a component of a batch is one vector load: the compiler
#: then packs the lanes into AVX vectors, not the x, y of one bond; so far in the gather
#: step's bond loop, not in the sweep's, whose per-lane crossing test splits the code);
#: ``sweep_chunk``: bonds per chunk of the sweep step (tibpm/sweep.py; the particles a chunk completes are advanced right
#: after it); ``sweep_domains``: domains of the sweep (None: chosen by ``choose_plan``);
#: ``sweep_max_halo``: by default, a sample whose plan leaves more than this fraction of the
#: particles in the halo (particles numbered far from their bonded neighbours) takes "gather".
TUNING = {"fuse": True, "hoist_coef": True, "few_div": True, "batch": 8,
          "lanes": True, "lanes_below": 50_000, "p_chunk": 512, "b_chunk": 64,
          "regs": True, "lanes_explore": 32,
          "simd": 8, "simd_max_history": 16, "lane_blocks": True, "sweep_chunk": 512,
          "sweep_domains": None, "sweep_max_halo": 0.3}


class _HoistedCoefficients:
    """Stands for the coefficient field in a law's channel update: inside the bond function
    it hands out the values loaded once into a local vector (a Taichi field read after a
    history store must be re-read: the compiler cannot tell the fields apart)."""

    def __init__(self, field, size):
        self.field, self.size, self.local = field, size, None

    def bind(self, local):
        self.local = local
        return 0

    def __getitem__(self, k):
        from taichi.lang import impl

        return impl.subscript(None, self.local, k)


# ---- arithmetic on "lane vectors": a 3-vector of W bonds is a list of 3 Taichi W-vectors
# (x, y and z of each bond). Plain Python, run at compile time inside the kernels: the same
# operation on W bonds side by side, which LLVM's SLP vectoriser packs into SIMD instructions.
_lv = held  # every intermediate W-vector held in a local variable


def _lv_dot(a, b):
    return _lv(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def _lv_cross(a, b):
    return [_lv(a[1] * b[2] - a[2] * b[1]), _lv(a[2] * b[0] - a[0] * b[2]),
            _lv(a[0] * b[1] - a[1] * b[0])]


def _lv_axpy(s, a, b):
    """s a + b (s a W-vector or a scalar)."""
    return [_lv(s * a[c] + b[c]) for c in range(3)]


def _lv_scale(s, a):
    return [_lv(s * a[c]) for c in range(3)]


def _lv_sub(a, b):
    return [_lv(a[c] - b[c]) for c in range(3)]


def _lv_reject(a, n):
    """a minus its component along the unit vectors n."""
    return _lv_axpy(-_lv_dot(a, n), n, a)


import warnings as _warnings

# the compile-time helpers above and the laws' ``advance``/``stress_of`` are plain Python on
# purpose; Taichi warns about every call of such a function from a kernel
_warnings.filterwarnings("ignore", category=SyntaxWarning,
                         message=r'.*Calling non-taichi function "(_lv\w*|advance|stress_of|'
                                 r'lane_forces|lane_vector_channel)"')


class InstabilityError(RuntimeError):
    """The run went unstable: non-finite state, or kinetic energy growing without bound."""

    def __init__(self, step: int, time: float, dt: float, dt_estimate: float, reason: str):
        self.step, self.time, self.dt, self.dt_estimate = step, time, dt, dt_estimate
        super().__init__(
            f"unstable at step {step} (t = {time:.6g} s): {reason}; time step Δt = {dt:.4g} s, "
            f"stable estimate {dt_estimate:.4g} s (Δt/estimate = {dt / dt_estimate:.3g}). "
            f"Lower time.safety_factor or raise the mass scaling.")


@dataclass
class GroupMotion:
    """Prescribed motion of a particle group: displacement
    d(t) = amplitude · sin(ω t + phase) + velocity · t (m), relative to the reference positions."""

    amplitude: tuple = (0.0, 0.0, 0.0)
    omega: float = 0.0
    velocity: tuple = (0.0, 0.0, 0.0)
    phase: float = 0.0


class Simulation:
    """One bonded sample on Taichi.

    system: the sample. law: a :class:`BondLaw`. alpha: tangential factor α (every k, μ of the
    shear and twist channels times α). tangential, moments: switch the shear force and the
    bending/twisting moments on. n_groups: groups 0..n_groups−1; ``motions[g]`` makes group g
    prescribed. dt: time step (s). accumulate: how bond forces reach the particles, "sweep"
    (CPU default), "gather" or "atomic" (GPU default); the others are measured in
    benchmarks/bench_bonds.py and give the same motion to rounding.
    """

    def __init__(self, system: BondedSystem, law: BondLaw, dt: float, *, alpha: float = 1.0,
                 tangential: bool = True, moments: bool = False, motions=None,
                 atomic_accumulate: bool | None = None, hist_layout: str = "auto",
                 lanes: bool | None = None, serial_below: int = 4000,
                 accumulate: str | None = None):
        self.system = system
        self.law = law
        self.alpha = float(alpha)
        self.tangential = bool(tangential)
        self.moments = bool(moments)
        self.motions = dict(motions or {})
        from .runtime import taichi_info

        on_cpu = taichi_info().get("arch", "x64") in ("x64", "arm64", "cpu")
        self._on_cpu = on_cpu
        self.serial = system.n_bonds < serial_below and on_cpu
        # force accumulation: "sweep" (CPU default, tibpm/sweep.py: forces added straight into
        # the particles, each particle advanced right after its last bond), "gather" (per-bond
        # force buffers summed per particle over a CSR list of its bonds) or "atomic" (atomic
        # adds from the bond loop, GPU default); atomic_accumulate=True/False is the older
        # spelling of "atomic"/"gather". The bond-history layout: per bond contiguous ("bond",
        # (B, H) row-major), per history slot contiguous ("channel") or in 8-bond blocks
        # ("block"). Defaults: the measured winners (benchmarks/bench_bonds.py,
        # results/performance.md) for the arch.
        chosen = accumulate is None and atomic_accumulate is None
        if accumulate is None:
            if atomic_accumulate is None:
                accumulate = "sweep" if on_cpu else "atomic"
            else:
                accumulate = "atomic" if atomic_accumulate else "gather"
        if accumulate not in ("sweep", "gather", "atomic"):
            raise ValueError(f"accumulate = {accumulate!r}: expected 'sweep', 'gather' or "
                             "'atomic'")
        if accumulate == "sweep" and not on_cpu:
            raise ValueError("accumulate = 'sweep' runs on a CPU arch only; use 'atomic'")
        threads = int(getattr(ti.lang.impl.current_cfg(), "cpu_max_num_threads", 1) or 1)
        self.sweep_plan = None
        if accumulate == "sweep":
            from .sweep import choose_plan, plan_sweep

            if TUNING.get("sweep_domains"):
                plan = plan_sweep(system.bond_i, system.bond_j, system.n_particles,
                                  TUNING["sweep_domains"], chunk=TUNING["sweep_chunk"])
            else:
                plan = choose_plan(system.bond_i, system.bond_j, system.n_particles, threads,
                                   chunk=TUNING["sweep_chunk"])
            if (chosen and not system.n_bonds < serial_below
                    and plan.halo_fraction(system.n_particles) > TUNING["sweep_max_halo"]):
                # particles numbered far from their bonded neighbours: the sweep would
                # advance most of them after the barrier, out of the cache
                accumulate = "gather"
            else:
                self.sweep_plan = plan
        n, nb = system.n_particles, system.n_bonds
        self.n_groups = int(max(system.group.max(initial=0), max(self.motions, default=0)) + 1)
        hpc = law.history_per_channel
        self.layout = {"normal": 1}
        cursor = 1 + hpc
        if self.tangential:
            self.layout["tangential"] = cursor
            cursor += 3 * hpc
        if self.moments:
            self.layout["bending"] = cursor
            cursor += 3 * hpc
            self.layout["twisting"] = cursor
            cursor += hpc
        if self.tangential or self.moments:
            # the bond axis at the end of the last step (unit vector): the vector histories
            # are turned from its plane into the new one
            self.layout["axis"] = cursor
            cursor += 3
        self.history_size = cursor
        # bonds side by side in SIMD lanes (CPU, not atomic, short histories: with long ones
        # the W bonds' histories overflow the registers), their history in 8-bond blocks
        self.simd = (int(TUNING["simd"]) if on_cpu and accumulate != "atomic"
                     and self.history_size <= TUNING["simd_max_history"] else 0)
        if hist_layout == "auto":
            hist_layout = ("block" if self.simd > 1 else "bond") if on_cpu else "channel"
        if hist_layout not in ("bond", "channel", "block"):
            raise ValueError(f"hist_layout = {hist_layout!r}: expected 'auto', 'bond', 'channel' or "
                             "'block'")
        self.accumulate = accumulate
        self.hist_layout = hist_layout

        vec = ti.types.vector(3, ti.f64)
        self.x = ti.Vector.field(3, ti.f64, n)
        self.x_ref = ti.Vector.field(3, ti.f64, n)
        self.v = ti.Vector.field(3, ti.f64, n)
        self.f = ti.Vector.field(3, ti.f64, n)
        self.radius = ti.field(ti.f64, n)
        self.inv_mass = ti.field(ti.f64, n)
        self.group = ti.field(ti.i32, n)
        rot = self.tangential or self.moments
        if rot:
            self.w = ti.Vector.field(3, ti.f64, n)
            self.torque = ti.Vector.field(3, ti.f64, n)
            self.inv_inertia = ti.field(ti.f64, n)
        # bond arrays in 8-bond blocks (SIMD lanes): per block component-major, so that a
        # component of the 8 bonds of a batch is 8 consecutive numbers (one vector load or
        # store); otherwise one vector per bond
        self.bond_blocks = self.simd > 1 and TUNING["lane_blocks"]

        def block_field(dtype, width):
            # (B, width) indexed [b, k], stored in blocks of 8 bonds, component-major per block
            arr = ti.field(dtype)
            ti.root.dense(ti.i, max(1, -(-nb // 8))).dense(ti.j, width).dense(ti.i, 8).place(arr)
            return arr

        def bond_array(dtype, width):
            if self.bond_blocks:
                return block_field(dtype, width)
            return ti.Vector.field(width, dtype, nb)

        self.bond_ij = bond_array(ti.i32, 2)
        # (rest length L, bond radius R_b, r_i / (r_i + r_j), A / L = π R_b² / L)
        self.bond_geom = bond_array(ti.f64, 4)
        if hist_layout == "bond":
            self.hist = ti.field(ti.f64, (nb, self.history_size))
        elif hist_layout == "channel":
            self.hist = ti.field(ti.f64)
            ti.root.dense(ti.j, self.history_size).dense(ti.i, nb).place(self.hist)
        else:  # blocks of 8 bonds, per block slot-major (8 consecutive bonds per cache line)
            self.hist = block_field(ti.f64, self.history_size)
        if self.accumulate == "gather":
            buf_layout = ti.Layout.SOA if hist_layout == "channel" else ti.Layout.AOS

            def buffer():
                if self.bond_blocks:
                    return bond_array(ti.f64, 3)
                return ti.Vector.field(3, ti.f64, nb, layout=buf_layout)

            self.bond_force_buf = buffer()  # force on i (j gets minus)
            if rot:
                self.bond_torque_i = buffer()
                self.bond_torque_j = buffer()
            # CSR list of each particle's bonds: entry 2 b + (0 if the particle is i, 1 if j)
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
        if accumulate == "sweep":
            plan = self.sweep_plan

            def index_field(values, width=1):
                fld = (ti.field(ti.i32, max(1, len(values))) if width == 1 else
                       ti.Vector.field(width, ti.i32, max(1, len(values))))
                if len(values):
                    fld.from_numpy(values)
                return fld

            self.sw_domain_chunks = index_field(plan.domain_chunks)
            self.sw_done_start = index_field(plan.done_start)
            self.sw_done = index_field(plan.done)
            self.sw_halo = index_field(plan.halo)
            self.sw_halo_start = index_field(plan.halo_start)
            self.sw_cross_code = index_field(plan.cross_code)
            self.sw_cross_slots = index_field(plan.cross_slots, 2)
            self.cross_f = ti.Vector.field(3, ti.f64, max(1, plan.n_slots))
            if rot:
                self.cross_t = ti.Vector.field(3, ti.f64, max(1, plan.n_slots))
        coef0 = law.coefficients(dt)
        self.coef = ti.field(ti.f64, len(coef0))
        g = self.n_groups
        self.g_prescribed = ti.field(ti.i32, g)
        self.g_amp = ti.Vector.field(3, ti.f64, g)
        self.g_vel = ti.Vector.field(3, ti.f64, g)
        self.g_omega = ti.field(ti.f64, g)
        self.g_phase = ti.field(ti.f64, g)
        self.g_force = ti.Vector.field(3, ti.f64, g)
        self.box = ti.Vector.field(3, ti.f64, ())
        self.scalars = ti.field(ti.f64, 4)  # kinetic energy, max |v|, non-finite count

        self.x.from_numpy(system.position)
        self.x_ref.from_numpy(system.position)
        self.radius.from_numpy(system.radius)
        self.group.from_numpy(system.group.astype(np.int32))
        r_i, r_j = system.radius[system.bond_i], system.radius[system.bond_j]
        self._fill_bond_array(self.bond_ij, np.stack([system.bond_i, system.bond_j],
                                                     1).astype(np.int32))
        self._fill_bond_array(self.bond_geom, np.stack(
            [system.rest_length, system.bond_radius, r_i / (r_i + r_j),
             np.pi * system.bond_radius ** 2 / system.rest_length], 1))
        self.box[None] = system.box_size.tolist()
        self.set_masses(system.mass, system.inertia)
        for gi, m in self.motions.items():
            self.set_motion(gi, m)
        self.set_dt(dt)
        if lanes is None:  # measured: lanes win below a few 1e4 bonds, the pool above
            lanes = TUNING["lanes"] and system.n_bonds < TUNING["lanes_below"]
        want_lanes = ((bool(lanes) or accumulate == "sweep") and on_cpu and threads >= 2
                      and not self.serial)
        self._lanes = threads if want_lanes else 1
        # barrier arrivals (slot 0), chunk counters of 3 phases (slots 8, 16, 24), total spins
        # at barriers (slot 32)
        self._sync = ti.field(ti.i64, 40)
        self._sync_err = ti.field(ti.i32, ())
        self._build_kernels(vec, rot)
        self.lanes_ok = False
        if want_lanes:
            self._sync.fill(0)
            self._sync_err[None] = 0
            self._probe_lanes(1 << 27)
            self.lanes_ok = self._sync_err[None] == 0
            self._sync.fill(0)
            self._sync_err[None] = 0
        self._barriers = 0
        self._phases = 0
        self._path_cost = {"lanes": None, "pool": None}  # s per step, smoothed over calls
        self._path_runs = {"lanes": 0, "pool": 0}  # the first call of each compiles it
        self._calls = 0
        self.reset()

    def _fill_bond_array(self, arr, values: np.ndarray):
        """Copy (B, width) values into a bond array (the blocks padded to a multiple of 8)."""
        if self.bond_blocks:
            padded = np.zeros((arr.shape[0],) + values.shape[1:], values.dtype)
            padded[:len(values)] = values
            arr.from_numpy(padded)
        elif len(values):
            arr.from_numpy(values)

    # ----------------------------------------------------------------- parameters
    def set_masses(self, mass, inertia):
        """Masses (N,) kg and moments of inertia (N,) kg·m² (prescribed groups ignore them)."""
        self.mass = np.asarray(mass, float)
        self.inertia = np.asarray(inertia, float)
        self.inv_mass.from_numpy(1.0 / self.mass)
        if self.tangential or self.moments:
            self.inv_inertia.from_numpy(1.0 / self.inertia)

    def set_dt(self, dt: float):
        self.dt = float(dt)
        self.coef.from_numpy(np.asarray(self.law.coefficients(self.dt), dtype=float))

    def set_motion(self, group: int, motion: GroupMotion):
        if not 0 < group < self.n_groups:
            raise ValueError(f"group {group}: prescribed groups are 1..{self.n_groups - 1}")
        self.motions[group] = motion
        self.g_prescribed[group] = 1
        self.g_amp[group] = list(map(float, motion.amplitude))
        self.g_vel[group] = list(map(float, motion.velocity))
        self.g_omega[group] = float(motion.omega)
        self.g_phase[group] = float(motion.phase)

    def reset(self):
        """Back to the reference configuration at rest, t = 0, all bond history zero."""
        self.step_count = 0
        self.time = 0.0
        self.x.from_numpy(self.system.position)
        self.v.fill(0.0)
        self.f.fill(0.0)
        if self.tangential or self.moments:
            self.w.fill(0.0)
            self.torque.fill(0.0)
        self.hist.fill(0.0)
        self._place_prescribed(0.0)
        if "axis" in self.layout:
            self._init_axis()

    # ----------------------------------------------------------------- kernels
    def _build_kernels(self, vec, rot):
        x, x_ref, v, f, radius, inv_mass, group = (self.x, self.x_ref, self.v, self.f,
                                                   self.radius, self.inv_mass, self.group)
        w = self.w if rot else None
        torque = self.torque if rot else None
        inv_inertia = self.inv_inertia if rot else None
        bond_ij, bond_geom, hist, coef = self.bond_ij, self.bond_geom, self.hist, self.coef
        g_prescribed, g_amp, g_vel, g_omega, g_phase, g_force = (
            self.g_prescribed, self.g_amp, self.g_vel, self.g_omega, self.g_phase, self.g_force)
        box, scalars = self.box, self.scalars
        tuning = dict(TUNING)
        hoist = tuning["hoist_coef"] and coef.shape[0] > 0
        coef_src = _HoistedCoefficients(coef, coef.shape[0]) if hoist else coef
        update, stress = self.law.make_channel_funcs(hist, coef_src)
        if hoist:
            # the stress readout (outside the bond function) reads the field itself
            _, stress = self.law.make_channel_funcs(hist, coef)
        few_div = tuning["few_div"]
        regs = tuning["regs"]
        batch = int(tuning.get("batch", 1)) if self._on_cpu else 1  # GPU: a bond per thread
        if self.simd > 1:
            batch = self.simd
        history_size = self.history_size
        n_full = self.system.n_bonds // batch
        n_batches = -(-self.system.n_bonds // batch)
        n_coef = coef.shape[0]
        self.fused = tuning["fuse"]
        hpc = self.law.history_per_channel
        tangential, moments = self.tangential, self.moments
        periodic = [bool(p) for p in self.system.periodic]
        any_periodic = any(periodic)
        off_n = 1
        off_t = self.layout.get("tangential", 0)
        off_b = self.layout.get("bending", 0)
        off_tw = self.layout.get("twisting", 0)
        off_ax = self.layout.get("axis", 0)
        alpha = self.alpha
        nb = self.system.n_bonds
        gather = self.accumulate == "gather"
        sweep = self.accumulate == "sweep"
        cross_code = self.sw_cross_code if sweep else None
        cross_slots = self.sw_cross_slots if sweep else None
        cross_f = self.cross_f if sweep else None
        cross_t = self.cross_t if sweep and rot else None
        bond_force_buf = self.bond_force_buf if gather else None
        bond_torque_i = self.bond_torque_i if gather and rot else None
        bond_torque_j = self.bond_torque_j if gather and rot else None
        adj_start = self.adj_start if gather else None
        adj = self.adj if gather else None
        pi = math.pi
        blocks = self.bond_blocks

        # ---- the bond arrays, in 8-bond blocks (bond_blocks) or a vector per bond
        @ti.func
        def bond_ends(b):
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

        @ti.func
        def deliver(b, i, j, force_i, torque_i, torque_j, crossing: ti.template()):
            # a bond's force on i (minus it on j) and its torques on i and j to the particles:
            # into the bond's buffers (gather), added atomically (atomic), or (sweep) added
            # straight, except (crossing) the ends that belong to a later domain, which go to
            # their crossing slots (tibpm/sweep.py)
            if ti.static(gather):
                store3(bond_force_buf, b, force_i)
                if ti.static(rot):
                    store3(bond_torque_i, b, torque_i)
                    store3(bond_torque_j, b, torque_j)
            elif ti.static(sweep):
                slot_i, slot_j = -1, -1
                if ti.static(crossing):
                    code = cross_code[b]
                    if code >= 0:
                        slot_i, slot_j = cross_slots[code][0], cross_slots[code][1]
                if slot_i < 0:
                    f[i] = f[i] + force_i
                    if ti.static(rot):
                        torque[i] = torque[i] + torque_i
                else:
                    cross_f[slot_i] = force_i
                    if ti.static(rot):
                        cross_t[slot_i] = torque_i
                if slot_j < 0:
                    f[j] = f[j] - force_i
                    if ti.static(rot):
                        torque[j] = torque[j] + torque_j
                else:
                    cross_f[slot_j] = -force_i
                    if ti.static(rot):
                        cross_t[slot_j] = torque_j
            else:
                f[i] += force_i
                f[j] -= force_i
                if ti.static(rot):
                    torque[i] += torque_i
                    torque[j] += torque_j

        @ti.func
        def displacement(gi, t):
            return g_amp[gi] * ti.sin(g_omega[gi] * t + g_phase[gi]) + g_vel[gi] * t

        @ti.func
        def turn_into_plane(b, off, n, turn):
            # every history vector v of a vector channel (v normal to the old axis a) turned
            # with the bond, by the smallest rotation taking a to n:
            # R v = v - (v.n) (a + n) / (1 + a.n), see plane_turn
            for h in ti.static(range(hpc)):
                base = off + 3 * h
                old = vec(hist[b, base], hist[b, base + 1], hist[b, base + 2])
                new = old - (old.dot(n) * turn[3]) * vec(turn[0], turn[1], turn[2])
                for c in ti.static(range(3)):
                    hist[b, base + c] = new[c]

        @ti.func
        def plane_turn(b, n):
            # (a + n, 1 / (1 + a.n)) of the old bond axis a (stored) and the new one n, and
            # n stored in a's place
            a = vec(hist[b, off_ax], hist[b, off_ax + 1], hist[b, off_ax + 2])
            for c in ti.static(range(3)):
                hist[b, off_ax + c] = n[c]
            s_an = a + n
            return ti.Vector([s_an[0], s_an[1], s_an[2], 1.0 / (1.0 + a.dot(n))], dt=ti.f64)

        @ti.func
        def vector_channel(b, off, de):
            s = vec(0.0, 0.0, 0.0)
            for c in ti.static(range(3)):
                s[c] = update(b, off + c, 3, de[c])
            return s

        @ti.func
        def bond_vector(b):
            # x_j - x_i (m), the minimum image on periodic axes
            i, j = bond_ends(b)
            d = x[j] - x[i]
            if ti.static(any_periodic):
                for a in ti.static(range(3)):
                    if ti.static(periodic[a]):
                        d[a] -= box[None][a] * ti.round(d[a] / box[None][a])
            return d

        @ti.func
        def bond_force(b, dt, crossing: ti.template()):
            if ti.static(hoist):
                coef_local = ti.Vector([coef[k] for k in ti.static(range(n_coef))], dt=ti.f64)
                ti.static(coef_src.bind(coef_local))
            i, j = bond_ends(b)
            geom = geometry(b)
            rest = geom[0]
            rb = geom[1]
            d = bond_vector(b)
            dist = d.norm()
            area = pi * rb * rb
            n = d / dist
            g_n = area / rest
            if ti.static(few_div):
                n = d * (1.0 / dist)
                g_n = geom[3]
            ext = dist - rest
            de_n = ext - hist[b, 0]
            hist[b, 0] = ext
            s_n = update(b, off_n, 1, de_n)
            force_i = (g_n * s_n) * n
            torque_i = vec(0.0, 0.0, 0.0)
            torque_j = vec(0.0, 0.0, 0.0)
            n_mid = n
            dist_mid = dist
            turn = ti.Vector([0.0, 0.0, 0.0, 0.0], dt=ti.f64)
            if ti.static(tangential or moments):
                turn = plane_turn(b, n)
                # the velocities are those of the middle of the step: pair them with the bond
                # axis of mid-step, which makes a rigid turn of θ per step exact to O(θ³)
                d_mid = d - (0.5 * dt) * (v[j] - v[i])
                dist_mid = d_mid.norm()
                if ti.static(few_div):
                    n_mid = d_mid * (1.0 / dist_mid)
                else:
                    n_mid = d_mid / dist_mid
            if ti.static(tangential):
                a_i = dist_mid * radius[i] / (radius[i] + radius[j])
                if ti.static(few_div):
                    a_i = dist_mid * geom[2]
                a_j = dist_mid - a_i
                v_rel = (v[j] + w[j].cross(-a_j * n_mid)) - (v[i] + w[i].cross(a_i * n_mid))
                du_t = (v_rel - v_rel.dot(n_mid) * n_mid) * dt
                du_t -= du_t.dot(n) * n
                turn_into_plane(b, off_t, n, turn)
                f_t = (alpha * g_n) * vector_channel(b, off_t, du_t)
                force_i += f_t
                if ti.static(few_div):
                    arm = n.cross(f_t)
                    torque_i += a_i * arm
                    torque_j += a_j * arm
                else:
                    torque_i += (a_i * n).cross(f_t)
                    torque_j += (a_j * n).cross(f_t)
            if ti.static(moments):
                inertia_b = 0.25 * pi * rb * rb * rb * rb
                dw = w[j] - w[i]
                dw_n = dw.dot(n_mid)
                dth_b = (dw - dw_n * n_mid) * dt
                dth_b -= dth_b.dot(n) * n
                turn_into_plane(b, off_b, n, turn)
                g_b = inertia_b / rest
                if ti.static(few_div):
                    g_b = geom[3] * (0.25 * rb * rb)
                m_b = g_b * vector_channel(b, off_b, dth_b)
                m_t = (alpha * 2.0 * g_b) * update(b, off_tw, 1, dw_n * dt) * n
                torque_i += m_b + m_t
                torque_j -= m_b + m_t
            deliver(b, i, j, force_i, torque_i, torque_j, crossing)

        simd = self.simd
        law = self.law

        def lane_forces(xi, xj, vi, vj, wi, wj, hist_in, geom, c_law, box_v, dt):
            # bond_force's arithmetic on W bonds side by side (plain Python on W-vectors, run
            # at compile time): loaded values in, (history, force, torques) out
            rest, rb, frac, g_n = geom
            d = _lv_sub(xj, xi)
            for a in range(3):
                if periodic[a]:
                    d[a] = _lv(d[a] - box_v[a] * ti.round(d[a] / box_v[a]))
            hist_out = list(hist_in)
            dist = _lv(ti.sqrt(_lv_dot(d, d)))
            n = _lv_scale(_lv(1.0 / dist), d)
            ext = _lv(dist - rest)
            hist_out[0] = ext
            new, s_n = law.advance(hist_in[off_n:off_n + hpc], ext - hist_in[0], c_law)
            hist_out[off_n:off_n + hpc] = new
            force = _lv_scale(_lv(g_n * s_n), n)
            zero = 0.0 * dist
            torque_i = torque_j = [zero, zero, zero]
            if tangential or moments:
                axis_old = hist_in[off_ax:off_ax + 3]
                hist_out[off_ax:off_ax + 3] = n
                turn = (_lv_axpy(1.0, axis_old, n), _lv(1.0 / (1.0 + _lv_dot(axis_old, n))))
                d_mid = _lv_axpy(-0.5 * dt, _lv_sub(vj, vi), d)
                dist_mid = _lv(ti.sqrt(_lv_dot(d_mid, d_mid)))
                n_mid = _lv_scale(_lv(1.0 / dist_mid), d_mid)
            if tangential:
                a_i = _lv(dist_mid * frac)
                a_j = _lv(dist_mid - a_i)
                v_rel = _lv_sub(_lv_axpy(1.0, vj, _lv_cross(wj, _lv_scale(-a_j, n_mid))),
                                _lv_axpy(1.0, vi, _lv_cross(wi, _lv_scale(a_i, n_mid))))
                du_t = _lv_reject(_lv_scale(dt, _lv_reject(v_rel, n_mid)), n)
                s_t = lane_vector_channel(hist_in, hist_out, off_t, n, turn, du_t, c_law)
                f_t = _lv_scale(_lv(alpha * g_n), s_t)
                force = _lv_axpy(1.0, f_t, force)
                arm = _lv_cross(n, f_t)
                torque_i = _lv_scale(a_i, arm)
                torque_j = _lv_scale(a_j, arm)
            if moments:
                dw = _lv_sub(wj, wi)
                dw_n = _lv_dot(dw, n_mid)
                dth_b = _lv_reject(_lv_scale(dt, _lv_axpy(-dw_n, n_mid, dw)), n)
                s_b = lane_vector_channel(hist_in, hist_out, off_b, n, turn, dth_b, c_law)
                new, s_tw = law.advance(hist_in[off_tw:off_tw + hpc], dw_n * dt, c_law)
                hist_out[off_tw:off_tw + hpc] = new
                g_b = _lv(g_n * (0.25 * rb * rb))
                m = _lv_axpy(_lv(alpha * 2.0 * g_b * s_tw), n, _lv_scale(g_b, s_b))
                torque_i = _lv_axpy(1.0, m, torque_i)
                torque_j = _lv_sub(torque_j, m)
            return hist_out, force, torque_i, torque_j

        def lane_vector_channel(hist_in, hist_out, off, n, turn, de, c_law):
            # turn_into_plane and vector_channel on W bonds: the history vectors (slots
            # off + 3 h + c) turned with the bond (turn: a + n, 1 / (1 + a.n)), then advanced
            turned = []
            for h in range(hpc):
                old = hist_in[off + 3 * h:off + 3 * h + 3]
                turned.append(_lv_axpy(_lv(-_lv_dot(old, n) * turn[1]), turn[0], old))
            s = []
            for c in range(3):
                new, s_c = law.advance([turned[h][c] for h in range(hpc)], de[c], c_law)
                for h in range(hpc):
                    hist_out[off + 3 * h + c] = new[h]
                s.append(s_c)
            return s

        particle_fields = (x, v, w) if rot else (x, v, v)

        @ti.func
        def bond_lanes(q, dt, crossing: ti.template()):
            # bond_force of the W bonds q W .. q W + W - 1 side by side: every input loaded
            # first, the arithmetic on W-vectors, every result stored last (no store between
            # two loads the compiler cannot tell apart, so that it packs the arithmetic)
            c_law = [coef[k] for k in ti.static(range(n_coef))]
            bs = [q * simd + l for l in ti.static(range(simd))]
            ends = [bond_ends(bs[l]) for l in ti.static(range(simd))]
            ii = [ends[l][0] for l in ti.static(range(simd))]
            jj = [ends[l][1] for l in ti.static(range(simd))]
            geoms = [geometry(bs[l]) for l in ti.static(range(simd))]
            geom = [ti.Vector([geoms[l][k] for l in ti.static(range(simd))], dt=ti.f64)
                    for k in ti.static(range(4))]
            hist_in = [ti.Vector([hist[bs[l], k] for l in ti.static(range(simd))], dt=ti.f64)
                       for k in ti.static(range(history_size))]
            at_i = [[ti.Vector([fld[ii[l]][c] for l in ti.static(range(simd))], dt=ti.f64)
                     for c in ti.static(range(3))] for fld in ti.static(particle_fields)]
            at_j = [[ti.Vector([fld[jj[l]][c] for l in ti.static(range(simd))], dt=ti.f64)
                     for c in ti.static(range(3))] for fld in ti.static(particle_fields)]
            box_v = [box[None][a] for a in ti.static(range(3))]
            hist_out, force, torque_i, torque_j = lane_forces(
                at_i[0], at_j[0], at_i[1], at_j[1], at_i[2], at_j[2], hist_in, geom, c_law,
                box_v, dt)
            for l in ti.static(range(simd)):
                for k in ti.static(range(history_size)):
                    hist[bs[l], k] = hist_out[k][l]
            if ti.static(gather):
                for l in ti.static(range(simd)):
                    store3(bond_force_buf, bs[l], vec(force[0][l], force[1][l], force[2][l]))
                if ti.static(rot):
                    for l in ti.static(range(simd)):
                        store3(bond_torque_i, bs[l],
                               vec(torque_i[0][l], torque_i[1][l], torque_i[2][l]))
                    for l in ti.static(range(simd)):
                        store3(bond_torque_j, bs[l],
                               vec(torque_j[0][l], torque_j[1][l], torque_j[2][l]))
            else:
                for l in ti.static(range(simd)):
                    deliver(bs[l], ii[l], jj[l], vec(force[0][l], force[1][l], force[2][l]),
                            vec(torque_i[0][l], torque_i[1][l], torque_i[2][l]),
                            vec(torque_j[0][l], torque_j[1][l], torque_j[2][l]), crossing)

        @ti.func
        def batch_or_rest(q, dt, crossing: ti.template()):
            # batch q of the bond loop: a whole batch, or (the last one) the remainder
            if q < n_full:
                bond_group(q, dt, crossing)
            else:
                for b in range(n_full * batch, nb):
                    bond_force(b, dt, crossing)

        @ti.func
        def bond_group(q, dt, crossing: ti.template()):
            # the batch q of bonds: side by side (simd) or unrolled one after the other
            if ti.static(simd > 1):
                bond_lanes(q, dt, crossing)
            else:
                for l in ti.static(range(batch)):
                    bond_force(q * batch + l, dt, crossing)

        @ti.func
        def gathered(p):
            # the particle's force and torque: the sum over its bonds' buffers (gather mode)
            fp = vec(0.0, 0.0, 0.0)
            tp = vec(0.0, 0.0, 0.0)
            for e in range(adj_start[p], adj_start[p + 1]):
                code = adj[e]
                b = code >> 1
                if code & 1 == 0:
                    fp += load3(bond_force_buf, b)
                    if ti.static(rot):
                        tp += load3(bond_torque_i, b)
                else:
                    fp -= load3(bond_force_buf, b)
                    if ti.static(rot):
                        tp += load3(bond_torque_j, b)
            return fp, tp

        @ti.func
        def gather_forces(p):
            fp, tp = gathered(p)
            f[p] = fp
            if ti.static(rot):
                torque[p] = tp

        @ti.func
        def force_of(p):
            # the particle's force and torque sums (f, torque)
            fp = f[p]
            tp = vec(0.0, 0.0, 0.0)
            if ti.static(rot):
                tp = torque[p]
            return fp, tp

        # particle updates with plain loads and stores: one loop iteration (one thread) owns p
        @ti.func
        def kick_with(p, dt, fp, tp):
            if g_prescribed[group[p]] == 0:
                v[p] = v[p] + (0.5 * dt * inv_mass[p]) * fp
                if ti.static(rot):
                    w[p] = w[p] + (0.5 * dt * inv_inertia[p]) * tp

        @ti.func
        def kick(p, dt):
            fp, tp = force_of(p)
            kick_with(p, dt, fp, tp)

        @ti.func
        def open_step(p, dt, t_new, fp, tp):
            # a step's first half-kick and drift to t_new (a prescribed particle: placed on
            # its path at t_new, its velocity the mean of the step)
            gi = group[p]
            if g_prescribed[gi] == 1:
                x_new = x_ref[p] + displacement(gi, t_new)
                v[p] = (x_new - x[p]) / dt
                x[p] = x_new
            else:
                kick_with(p, dt, fp, tp)
                x[p] = x[p] + dt * v[p]

        @ti.func
        def close_open(p, dt, t_new, close):
            # gather mode, fused: the closing half-kick of the previous step and this step's
            # kick and drift with the gathered force and torque kept in registers (stored to
            # f, torque only by the closing loop of a call)
            fp, tp = force_of(p)
            if close:
                fp, tp = gathered(p)
                kick_with(p, dt, fp, tp)
            open_step(p, dt, t_new, fp, tp)

        @ti.func
        def kick_drift(p, dt, t_new):
            fp, tp = force_of(p)
            open_step(p, dt, t_new, fp, tp)
            if ti.static(not gather):
                f[p] = vec(0.0, 0.0, 0.0)
                if ti.static(rot):
                    torque[p] = vec(0.0, 0.0, 0.0)

        @ti.func
        def end_kick(p, dt):
            if ti.static(gather):
                gather_forces(p)
            kick(p, dt)

        n_particles = self.system.n_particles

        @ti.kernel
        def step(dt: ti.f64, t_new: ti.f64):
            for p in range(n_particles):
                kick_drift(p, dt, t_new)
            for b in range(nb):
                bond_force(b, dt, False)
            for p in range(n_particles):
                end_kick(p, dt)

        @ti.kernel
        def step_open(dt: ti.f64, t_new: ti.f64, close_previous: ti.i32):
            # one step left open: the closing half-kick (and force gather) is done by the next
            # call's particle loop (close_previous = 1) or by close_step
            for p in range(n_particles):
                if ti.static(gather and regs):
                    close_open(p, dt, t_new, close_previous != 0)
                else:
                    if close_previous:
                        end_kick(p, dt)
                    kick_drift(p, dt, t_new)
            if ti.static(batch > 1):
                for q in range(n_batches):
                    batch_or_rest(q, dt, False)
            else:
                for b in range(nb):
                    bond_force(b, dt, False)

        # the two phases of a pool step alone (benchmarks/bench_phases.py times them)
        @ti.kernel
        def bonds_only(dt: ti.f64):
            for q in range(n_batches):
                batch_or_rest(q, dt, False)

        @ti.kernel
        def particles_only(dt: ti.f64, t_new: ti.f64):
            for p in range(n_particles):
                close_open(p, dt, t_new, True)

        self._bonds_only = bonds_only if batch > 1 and gather else None
        self._particles_only = particles_only if gather and regs else None

        @ti.kernel
        def close_step(dt: ti.f64):
            for p in range(n_particles):
                end_kick(p, dt)

        @ti.kernel
        def step_serial(dt: ti.f64, t0: ti.f64, n: ti.i32):
            # several steps in one launch, on one thread: for small samples, where the cost of
            # starting parallel loops exceeds the work
            ti.loop_config(serialize=True)
            for k in range(n):
                t_new = t0 + (k + 1) * dt
                for p in range(n_particles):
                    kick_drift(p, dt, t_new)
                for b in range(nb):
                    bond_force(b, dt, False)
                for p in range(n_particles):
                    end_kick(p, dt)

        @ti.kernel
        def compute_forces(dt: ti.f64):
            # bond forces of the current positions and velocities, without moving anything
            for p in range(n_particles):
                f[p] = vec(0.0, 0.0, 0.0)
                if ti.static(rot):
                    torque[p] = vec(0.0, 0.0, 0.0)
            if ti.static(sweep):  # straight adds: one thread
                ti.loop_config(serialize=True)
                for b in range(nb):
                    bond_force(b, dt, False)
            else:
                for b in range(nb):
                    bond_force(b, dt, False)
            if ti.static(gather):
                for p in range(n_particles):
                    gather_forces(p)

        @ti.kernel
        def init_axis():
            # the bond axes of the present positions into the history (no bond force yet)
            for b in range(nb):
                n = bond_vector(b).normalized()
                for c in ti.static(range(3)):
                    hist[b, off_ax + c] = n[c]

        self._init_axis = init_axis

        @ti.kernel
        def place_prescribed(t: ti.f64):
            for p in x:
                gi = group[p]
                if g_prescribed[gi] == 1:
                    x[p] = x_ref[p] + displacement(gi, t)

        @ti.kernel
        def sum_group_forces():
            for gi in g_force:
                g_force[gi] = vec(0.0, 0.0, 0.0)
            for p in x:
                g_force[group[p]] += f[p]

        @ti.kernel
        def diagnostics():
            for k in range(4):
                scalars[k] = 0.0
            for p in x:
                if g_prescribed[group[p]] == 0:
                    ke = 0.5 * v[p].norm_sqr() / inv_mass[p]
                    if ti.static(rot):
                        ke += 0.5 * w[p].norm_sqr() / inv_inertia[p]
                    scalars[0] += ke
                    ti.atomic_max(scalars[1], v[p].norm())
                    if not (ke >= 0.0 and ke < 1e300):
                        scalars[2] += 1.0

        @ti.kernel
        def normal_stress_of_bonds(out: ti.types.ndarray()):
            for b in range(nb):
                out[b] = stress(b, off_n, 1)

        # ---- several steps in one launch on all CPU threads: one task per thread ("lane"),
        # the phases of a step (particles, bonds) separated by a spin barrier on a counter,
        # work inside a phase handed out in chunks from a per-phase counter (load balance).
        # Saves the thread-pool wake-up and the launch of every parallel loop of every step.
        n_lanes = self._lanes
        sync, sync_err = self._sync, self._sync_err
        p_chunk, b_chunk = TUNING["p_chunk"], TUNING["b_chunk"]  # particles; batches of bonds
        n_pchunks = -(-n_particles // p_chunk)
        n_bchunks = -(-n_batches // b_chunk) if batch > 1 else -(-nb // (b_chunk * 8))
        spin_limit = 1 << 34
        # one lane per task of the range-for: Taichi's CPU backend hands out range-for
        # iterations in tasks of 512 (its adaptive block size, 512..1024 iterations), so lane k
        # is iteration 512 k; the probe at construction checks that the lanes do run at once
        lane_grain = 512

        @ti.func
        def barrier(target):
            ti.atomic_add(sync[0], ti.i64(1))
            spins = ti.i64(0)
            while ti.atomic_add(sync[0], ti.i64(0)) < target * n_lanes:
                spins += 1
                if spins > ti.i64(spin_limit):
                    spins += ti.i64(1 << 50)  # flags the error to step()
                    break
            ti.atomic_add(sync[32], spins)  # total wait, read by step() after each call

        @ti.func
        def open_phase(m, lane):
            # lane 0 clears the chunk counter of phase m + 1 (last used by phase m - 2, which
            # every lane has left)
            if lane == 0:
                ti.atomic_min(sync[ti.i32(8 * (1 + (m + 1) % 3))], ti.i64(0))

        @ti.func
        def grab(m):
            # the next chunk of phase m (counters 64 bytes apart: no false sharing)
            return ti.i32(ti.atomic_add(sync[ti.i32(8 * (1 + m % 3))], ti.i64(1)))

        @ti.func
        def bond_chunk(c, dt):
            if ti.static(batch > 1):
                for q in range(c * b_chunk, ti.min((c + 1) * b_chunk, n_batches)):
                    batch_or_rest(q, dt, False)
            else:
                for b in range(c * b_chunk * 8, ti.min((c + 1) * b_chunk * 8, nb)):
                    bond_force(b, dt, False)

        @ti.func
        def particle_phase(m, dt, t_new, close, last: ti.template()):
            # the particles in chunks: the closing half-kick only (last), or the closing
            # half-kick (when close) with the next kick and drift
            while True:
                c = grab(m)
                if c >= n_pchunks:
                    break
                for p in range(c * p_chunk, ti.min((c + 1) * p_chunk, n_particles)):
                    if ti.static(last):
                        end_kick(p, dt)
                    elif ti.static(gather and regs):
                        close_open(p, dt, t_new, close)
                    else:
                        if close:
                            end_kick(p, dt)
                        kick_drift(p, dt, t_new)

        @ti.kernel
        def step_lanes(dt: ti.f64, t0: ti.f64, n: ti.i32, close_first: ti.i32,
                       bar0: ti.i64, phase0: ti.i64):
            for it in range(n_lanes * lane_grain):
                if it % lane_grain != 0:
                    continue
                lane = it // lane_grain
                m = phase0
                bar = bar0
                for k in range(n):
                    t_new = t0 + (k + 1) * dt
                    close = k > 0 or close_first != 0
                    open_phase(m, lane)
                    particle_phase(m, dt, t_new, close, False)
                    m += 1
                    bar += 1
                    barrier(bar)
                    open_phase(m, lane)
                    while True:
                        c = grab(m)
                        if c >= n_bchunks:
                            break
                        bond_chunk(c, dt)
                    m += 1
                    bar += 1
                    barrier(bar)
                open_phase(m, lane)
                particle_phase(m, dt, t0 + n * dt, True, True)

        @ti.kernel
        def probe_lanes(limit: ti.i64):
            # do n_lanes tasks run at once? each waits (bounded) for all to arrive
            for it in range(n_lanes * lane_grain):
                if it % lane_grain != 0:
                    continue
                ti.atomic_add(sync[0], ti.i64(1))
                spins = ti.i64(0)
                while ti.atomic_add(sync[0], ti.i64(0)) < n_lanes:
                    spins += 1
                    if spins > limit:
                        sync_err[None] = 1
                        break

        self._step_lanes = step_lanes
        self._probe_lanes = probe_lanes
        self._step_sweep = None
        if sweep:
            self._step_sweep = self._build_sweep_kernel(
                vec, rot, locals_=dict(
                    barrier=barrier, open_phase=open_phase, grab=grab, force_of=force_of,
                    kick_with=kick_with, open_step=open_step, batch_or_rest=batch_or_rest,
                    bond_force=bond_force, n_lanes=n_lanes, lane_grain=lane_grain,
                    p_chunk=p_chunk, n_particles=n_particles, batch=batch,
                    n_batches=n_batches, nb=nb))
        self._step_kernel = step
        self._step_open = step_open
        self._close_step = close_step
        self._step_serial = step_serial
        self.compute_forces = lambda: compute_forces(self.dt)
        self._place_prescribed = place_prescribed
        self._sum_group_forces = sum_group_forces
        self._diagnostics = diagnostics
        self._normal_stress = normal_stress_of_bonds

    def _build_sweep_kernel(self, vec, rot, locals_):
        """The sweep step (tibpm/sweep.py) on all threads: n steps in one launch, per step a
        sweep of the domains (bonds chunk by chunk, each followed by the particles it
        completes), a barrier, the halo particles, a barrier."""
        L = locals_
        barrier, open_phase, grab = L["barrier"], L["open_phase"], L["grab"]
        force_of, kick_with, open_step = L["force_of"], L["kick_with"], L["open_step"]
        batch_or_rest, bond_force = L["batch_or_rest"], L["bond_force"]
        n_lanes, lane_grain, p_chunk = L["n_lanes"], L["lane_grain"], L["p_chunk"]
        n_particles, batch, n_batches, nb = (L["n_particles"], L["batch"], L["n_batches"],
                                             L["nb"])
        f = self.f
        torque = self.torque if rot else None
        plan = self.sweep_plan
        domain_chunks, done_start, done = self.sw_domain_chunks, self.sw_done_start, self.sw_done
        halo, halo_start = self.sw_halo, self.sw_halo_start
        cross_f = self.cross_f
        cross_t = self.cross_t if rot else None
        n_domains, n_halo, chunk = plan.n_domains, len(plan.halo), plan.chunk
        n_pchunks = -(-n_particles // p_chunk)
        h_chunk = 256
        n_hchunks = -(-n_halo // h_chunk)
        batches_per_chunk = chunk // batch if batch > 1 else 0

        @ti.func
        def advance(p, dt, t_new, close, open_next):
            # the closing half-kick of the step just computed (close) and (open_next) the
            # next step's half-kick and drift, the force sums cleared for its bonds
            fp, tp = force_of(p)
            if close:
                kick_with(p, dt, fp, tp)
            if open_next:
                open_step(p, dt, t_new, fp, tp)
                f[p] = vec(0.0, 0.0, 0.0)
                if ti.static(rot):
                    torque[p] = vec(0.0, 0.0, 0.0)

        @ti.func
        def sweep_domain(d, dt, t_new, open_next):
            for k in range(domain_chunks[d], domain_chunks[d + 1]):
                if ti.static(batch > 1):
                    for q in range(k * batches_per_chunk,
                                   ti.min((k + 1) * batches_per_chunk, n_batches)):
                        batch_or_rest(q, dt, True)
                else:
                    for b in range(k * chunk, ti.min((k + 1) * chunk, nb)):
                        bond_force(b, dt, True)
                for e in range(done_start[k], done_start[k + 1]):
                    advance(done[e], dt, t_new, True, open_next)

        @ti.func
        def halo_chunk(c, dt, t_new, open_next):
            for e in range(c * h_chunk, ti.min((c + 1) * h_chunk, n_halo)):
                p = halo[e]
                fp = f[p]
                tp = vec(0.0, 0.0, 0.0)
                if ti.static(rot):
                    tp = torque[p]
                for slot in range(halo_start[e], halo_start[e + 1]):
                    fp += cross_f[slot]
                    if ti.static(rot):
                        tp += cross_t[slot]
                f[p] = fp
                if ti.static(rot):
                    torque[p] = tp
                advance(p, dt, t_new, True, open_next)

        @ti.func
        def phase(kind: ti.template(), m, bar, lane, dt, t_next, open_next):
            # phase m of the launch, its work handed out in pieces, ended by barrier bar:
            # kind 0 the first half-kick and drift of every particle (chunks), 1 the sweep of
            # the domains, 2 the halo particles (chunks)
            open_phase(m, lane)
            pieces = ti.static([n_pchunks, n_domains, n_hchunks][kind])
            while True:
                c = grab(m)
                if c >= pieces:
                    break
                if ti.static(kind == 0):
                    for p in range(c * p_chunk, ti.min((c + 1) * p_chunk, n_particles)):
                        advance(p, dt, t_next, False, True)
                elif ti.static(kind == 1):
                    sweep_domain(c, dt, t_next, open_next)
                else:
                    halo_chunk(c, dt, t_next, open_next)
            barrier(bar)

        @ti.kernel
        def step_sweep(dt: ti.f64, t0: ti.f64, n: ti.i32, bar0: ti.i64, phase0: ti.i64):
            # from a closed state at t0 (forces of the positions in f, torque): the first
            # half-kick and drift of all particles, then n steps of (sweep, halo); phases
            # phase0 .. phase0 + 2n, barriers bar0 + 1 .. bar0 + 2n + 1
            for it in range(n_lanes * lane_grain):
                if it % lane_grain != 0:
                    continue
                lane = it // lane_grain
                phase(0, phase0, bar0 + 1, lane, dt, t0 + dt, True)
                for k in range(n):
                    t_next = t0 + (k + 2) * dt
                    open_next = k < n - 1
                    phase(1, phase0 + 1 + 2 * k, bar0 + 2 + 2 * k, lane, dt, t_next, open_next)
                    phase(2, phase0 + 2 + 2 * k, bar0 + 3 + 2 * k, lane, dt, t_next, open_next)

        return step_sweep

    # ----------------------------------------------------------------- stepping
    def step(self, n: int = 1):
        """Advance ``n`` steps of Δt. On a CPU: serially on one thread for small samples
        (fewer than ``serial_below`` bonds), else (``accumulate="sweep"``) all n steps in one
        launch on all threads (tibpm/sweep.py); with ``accumulate="gather"`` one launch per
        call with barriers between phases ("lanes") or one per step (the thread pool),
        whichever measured faster. On a GPU one launch per step (plus a closing loop)."""
        dt, step_kernel = self.dt, self._step_kernel
        base_count, base_time = self.step_count, self.time
        sweep = self.accumulate == "sweep"
        path = (self._choose_path() if (self.lanes_ok and n > 0 and not self.serial
                                        and not sweep) else None)
        clock = time.perf_counter()
        if self.serial or (sweep and not self.lanes_ok):
            self._step_serial(dt, base_time, n)
        elif sweep:
            if n > 0:
                self._step_sweep(dt, base_time, n, self._barriers, self._phases)
                self._barriers += 1 + 2 * n
                self._phases += 1 + 2 * n
                if int(self._sync[32]) >= 1 << 50:
                    raise RuntimeError("step kernel: a thread waited too long at a barrier "
                                       "(are all CPU threads running?); construct with "
                                       "accumulate='gather'")
        elif path == "lanes":
            self._step_lanes(dt, base_time, n, 0, self._barriers, self._phases)
            self._barriers += 2 * n
            self._phases += 2 * n + 1
            if int(self._sync[32]) >= 1 << 50:
                raise RuntimeError("step kernel: a thread waited too long at a barrier (are "
                                   "all CPU threads running?); construct with lanes=False")
        elif self.fused and n > 0:
            step_open = self._step_open
            for k in range(1, n + 1):
                step_open(dt, base_time + k * dt, 0 if k == 1 else 1)
            self._close_step(dt)
        else:
            for k in range(1, n + 1):
                step_kernel(dt, base_time + k * dt)
        if path is not None:  # CPU kernels return when done: the wall time is the step's
            self._path_runs[path] += 1
            if self._path_runs[path] > 1:
                cost = (time.perf_counter() - clock) / n
                old = self._path_cost[path]
                self._path_cost[path] = cost if old is None else 0.7 * old + 0.3 * cost
        self.step_count = base_count + n
        self.time = base_time + n * dt

    def _choose_path(self) -> str:
        """Lanes or the thread pool for the next call: the one with the smaller wall time per
        step so far; the other is timed again every ``TUNING["lanes_explore"]`` calls."""
        self._calls += 1
        lanes, pool = self._path_cost["lanes"], self._path_cost["pool"]
        if lanes is None:
            return "lanes"
        if pool is None:
            return "pool"  # (twice: the first call compiles)
        best = "lanes" if lanes <= pool else "pool"
        if self._calls % TUNING["lanes_explore"] == 0:
            return "pool" if best == "lanes" else "lanes"
        return best

    def group_forces(self) -> np.ndarray:
        """(n_groups, 3) N: the sum of bond forces on each group's particles at the last step
        (for a prescribed group, minus the force its drive exerts on the sample)."""
        self._sum_group_forces()
        return self.g_force.to_numpy()

    def diagnostics(self) -> dict:
        """Kinetic energy (J) and largest speed (m/s) of the free particles, non-finite count."""
        self._diagnostics()
        s = self.scalars.to_numpy()
        return {"kinetic_energy": float(s[0]), "max_speed": float(s[1]),
                "non_finite": int(s[2])}

    def bond_normal_force(self) -> np.ndarray:
        """(B,) N: the normal force of every bond, positive in tension."""
        out = np.zeros(self.system.n_bonds)
        self._normal_stress(out)
        area = np.pi * self.system.bond_radius ** 2
        return out * area / self.system.rest_length

    def state(self) -> dict:
        """Copies of the particle state: position, velocity (N, 3), force (N, 3), and when
        rotation is on, angular velocity and torque (N, 3)."""
        out = {"position": self.x.to_numpy(), "velocity": self.v.to_numpy(),
               "force": self.f.to_numpy()}
        if self.tangential or self.moments:
            out["angular_velocity"] = self.w.to_numpy()
            out["torque"] = self.torque.to_numpy()
        return out

    def bytes_per_bond(self) -> int:
        """Bytes of per-bond state: indices, geometry and law history (f64), and in gather mode
        the per-bond force (and torque) buffers and the two CSR entries (i32)."""
        size = 2 * 4 + 4 * 8 + 8 * self.history_size
        if self.accumulate == "gather":
            size += 8 * (9 if (self.tangential or self.moments) else 3) + 2 * 4
        if self.accumulate == "sweep":
            size += 4  # the crossing code
        return size

    def force_terms(self) -> list[str]:
        """The force terms compiled into the step kernel."""
        terms = [f"bond normal force ({self.law.describe()})"]
        if self.tangential:
            terms.append(f"bond tangential force (α = {self.alpha})")
        if self.moments:
            terms += [f"bond bending moment (α = {self.alpha} on twist)", "bond twisting moment"]
        if self.motions:
            terms.append("prescribed motion of groups " + ", ".join(map(str, sorted(self.motions))))
        if any(self.system.periodic):
            axes = "".join("xyz"[a] for a in range(3) if self.system.periodic[a])
            terms.append(f"periodic minimum image along {axes}")
        return terms

    def run(self, n_steps: int, every: int, on_sample=None, check_every: int = 50,
            dt_estimate=None, growth_limit: float = 1e8):
        """Advance ``n_steps``, calling ``on_sample(sim)`` every ``every`` steps (and at the
        end), and checking stability every ``check_every`` steps.

        Raises :class:`InstabilityError` on non-finite state or when the kinetic energy grows
        by more than ``growth_limit`` over the largest value seen in the first checks plus the
        energy scale of the prescribed motions.
        """
        dt_estimate = dt_estimate or self.dt
        done = 0
        ke_ref = None
        check_every = max(1, min(check_every, every))
        next_sample = every
        while done < n_steps:
            chunk = min(check_every, n_steps - done, next_sample - done)
            self.step(chunk)
            done += chunk
            d = self.diagnostics()
            ke = d["kinetic_energy"]
            if d["non_finite"] or not math.isfinite(ke):
                raise InstabilityError(self.step_count, self.time, self.dt, dt_estimate,
                                       "non-finite particle state")
            if ke_ref is None:
                ke_ref = max(ke, 1e-300)
            elif ke > growth_limit * ke_ref and ke > 1e-30:
                raise InstabilityError(self.step_count, self.time, self.dt, dt_estimate,
                                       f"kinetic energy grew from {ke_ref:.3g} J to {ke:.3g} J")
            else:
                ke_ref = max(ke_ref, min(ke, ke_ref * 10.0))
            if done == next_sample or done == n_steps:
                if on_sample is not None:
                    on_sample(self)
                next_sample += every
