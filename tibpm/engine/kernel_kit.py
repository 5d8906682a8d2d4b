"""What the step-kernel builders share: the fields and sizes the Simulation hands them, and the
Taichi functions and kernels each builder adds for the next (:mod:`tibpm.engine.bond_loop`,
:mod:`tibpm.engine.integrator`, :mod:`tibpm.engine.step_paths`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

Func = Callable[..., Any]  # a Taichi function or kernel


@dataclass
class KernelKit:
    # --- given by the Simulation
    state: Any            # ParticleState: x, v, f, ω, torque, masses (N,) fields
    model: Any            # BondModel: the one-bond kinematics, forces and the space
    hist: Any             # the bonds' law history field (B, H) f64
    box: Any              # the box lengths, 0-d 3-vector field (m)
    mode: str             # accumulation: "domains", "gather" or "atomic"
    tuning: Any           # Tuning: the code choices
    batch: int            # bonds per iteration of the bond loop
    n_particles: int      # N
    n_bonds: int          # B
    n_batches: int        # ⌈B / batch⌉
    g_force: Any          # per-group force sums (n_groups, 3) N
    sync: Any             # spin-barrier counters (40,) i64
    sync_err: Any         # 1 when the spin probe found the threads not running at once
    n_tasks: int          # tasks of a one-launch step (1 when spin barriers are off)
    domain_plan: Any      # DomainPlan of the domains step, or None
    domain_fields: dict | None  # the plan's index fields and crossing slots, or None
    access: tuple         # (ends(b), geometry(b), load3, store3) of bond arrays
    deliver: Func         # hands a bond's force and torques to its particles
    bond_batch: Func      # bond_batch(q, dt, crossing): the bonds of batch q
    bond_one: Func        # bond_one(b, dt, crossing): bond b alone
    pair_terms: list      # (pair_force(k, dt), launch count) of every pair-loop term
    step_begins: list     # Taichi functions (t_new, dt) run at each step's beginning
    updates: dict         # the particle updates of integrator.build_particle_updates
    # --- added by step_paths.serial_pool
    end_kick: Func = None
    kick_drift: Func = None
    close_open: Func = None
    all_forces: Func = None
    step_open: Func = None
    close_step: Func = None
    bonds_only: Func = None
    particles_only: Func = None
    step_serial: Func = None
    compute_forces: Func = None
    place_all: Func = None
    sum_group_forces: Func = None
    # --- added by step_paths.spin
    barrier: Func = None
    open_phase: Func = None
    grab: Func = None
    probe: Func = None
    step_spin: Func = None
    # --- added by step_paths.domain_step
    step_domains: Func = None
