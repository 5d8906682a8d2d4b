"""The step paths: kernels that advance n steps, each built from the same bond loop
(:mod:`tibpm.engine.bond_loop`) and particle updates (:mod:`tibpm.engine.integrator`).

- serial: all n steps in one launch on one thread (small samples);
- pool: a launch per step on Taichi's thread pool (a particle loop that closes the previous
  step and opens this one, then the bond loop), and a closing loop at the end of a call;
- spin: all n steps in one launch, one task per CPU thread, spin barriers between the phases
  (:func:`build_spin_step`); the domains step (:mod:`tibpm.engine.step_paths.domain_step`) uses the
  same barriers.
``kit`` is the namespace the builder fills: the Taichi functions (``bond_batch``,
``bond_one``, ``deliver``, the particle updates), sizes and flags.
"""


import taichi as ti

vec = ti.types.vector(3, ti.f64)


def build_particle_phases(kit):
    """end_kick(p, dt): the closing half-kick; kick_drift(p, dt, t_new): the next step's
    half-kick and drift (force sums then cleared, except in gather mode); close_open(p, dt,
    t_new, close): gather mode, both with the gathered sums kept in registers."""
    u, gather = kit.updates, kit.mode == "gather"
    force_of, kick, open_step, zero_sums, gathered = (u["force_of"], u["kick"], u["open_step"],
                                                      u["zero_sums"], u["gathered"])
    f, torque, rot = kit.state.f, kit.state.torque, kit.state.rotation

    @ti.func
    def end_kick(p, dt):
        if ti.static(gather):
            fp, tp = gathered(p)
            f[p] = fp
            if ti.static(rot):
                torque[p] = tp
        fp, tp = force_of(p)
        kick(p, dt, fp, tp)

    @ti.func
    def kick_drift(p, dt, t_new):
        fp, tp = force_of(p)
        open_step(p, dt, t_new, fp, tp)
        if ti.static(not gather):
            zero_sums(p)

    @ti.func
    def close_open(p, dt, t_new, close):
        fp, tp = force_of(p)
        if close:
            fp, tp = gathered(p)
            kick(p, dt, fp, tp)
        open_step(p, dt, t_new, fp, tp)

    kit.end_kick, kit.kick_drift, kit.close_open = end_kick, kick_drift, close_open


def build_forces_loop(kit):
    """all_forces(dt, t): the terms' step beginnings at t (the time of the present positions),
    the bond loop (batches) and every pair-loop term, as parallel loops."""
    bond_batch, pairs, begins = kit.bond_batch, kit.pair_terms, kit.step_begins
    n_batches = kit.n_batches

    @ti.func
    def all_forces(dt, t):
        for k in ti.static(range(len(begins))):
            begins[k](t, dt)
        for q in range(n_batches):
            bond_batch(q, dt, False)
        for k in ti.static(range(len(pairs))):
            for m in range(pairs[k][1]):
                pairs[k][0](m, dt)

    kit.all_forces = all_forces


def build_pool(kit):
    """step_open(dt, t_new, close_previous), close_step(dt), and the two phases alone
    (bonds_only, particles_only: benchmarks/bench_phases.py times them)."""
    n, gather = kit.n_particles, kit.mode == "gather"
    end_kick, kick_drift, close_open = kit.end_kick, kit.kick_drift, kit.close_open
    all_forces, bond_batch, n_batches = kit.all_forces, kit.bond_batch, kit.n_batches

    @ti.kernel
    def step_open(dt: ti.f64, t_new: ti.f64, close_previous: ti.i32):
        # one step left open: its closing half-kick (and force gather) is done by the next
        # call's particle loop (close_previous = 1) or by close_step
        for p in range(n):
            if ti.static(gather):
                close_open(p, dt, t_new, close_previous != 0)
            else:
                if close_previous:
                    end_kick(p, dt)
                kick_drift(p, dt, t_new)
        all_forces(dt, t_new)

    @ti.kernel
    def close_step(dt: ti.f64):
        for p in range(n):
            end_kick(p, dt)

    @ti.kernel
    def bonds_only(dt: ti.f64):
        for q in range(n_batches):
            bond_batch(q, dt, False)

    @ti.kernel
    def particles_only(dt: ti.f64, t_new: ti.f64):
        for p in range(n):
            close_open(p, dt, t_new, True)

    kit.step_open, kit.close_step = step_open, close_step
    kit.bonds_only = bonds_only if gather else None
    kit.particles_only = particles_only if gather else None


def build_serial(kit):
    """step_serial(dt, t0, n): n steps in one launch on one thread."""
    n_p, nb = kit.n_particles, kit.n_bonds
    end_kick, kick_drift, bond_one, pairs = kit.end_kick, kit.kick_drift, kit.bond_one, kit.pair_terms
    begins = kit.step_begins

    @ti.kernel
    def step_serial(dt: ti.f64, t0: ti.f64, n: ti.i32):
        ti.loop_config(serialize=True)
        for k in range(n):
            t_new = t0 + (k + 1) * dt
            for p in range(n_p):
                kick_drift(p, dt, t_new)
            for m in ti.static(range(len(begins))):
                begins[m](t_new, dt)
            for b in range(nb):
                bond_one(b, dt, False)
            for m in ti.static(range(len(pairs))):
                for e in range(pairs[m][1]):
                    pairs[m][0](e, dt)
            for p in range(n_p):
                end_kick(p, dt)

    kit.step_serial = step_serial


def build_utilities(kit):
    """compute_forces(dt, t) (the forces of the present state at time t, nothing moved, histories
    advanced), place(t) (prescribed particles to their path), sum_group_forces()."""
    n_p, nb, gather, domains = kit.n_particles, kit.n_bonds, kit.mode == "gather", kit.mode == "domains"
    zero_sums, gathered, place = kit.updates["zero_sums"], kit.updates["gathered"], kit.updates["place"]
    bond_one, all_forces, state = kit.bond_one, kit.all_forces, kit.state
    f, torque, rot, group, g_force = state.f, state.torque, state.rotation, state.group, kit.g_force

    @ti.kernel
    def compute_forces(dt: ti.f64, t: ti.f64):
        for p in range(n_p):
            zero_sums(p)
        if ti.static(domains):  # straight adds: one thread
            ti.loop_config(serialize=True)
            for b in range(nb):
                bond_one(b, dt, False)
        else:
            all_forces(dt, t)
        if ti.static(gather):
            for p in range(n_p):
                fp, tp = gathered(p)
                f[p] = fp
                if ti.static(rot):
                    torque[p] = tp

    @ti.kernel
    def place_all(t: ti.f64):
        for p in range(n_p):
            place(p, t)

    @ti.kernel
    def sum_group_forces():
        for gi in g_force:
            g_force[gi] = vec(0.0, 0.0, 0.0)
        for p in range(n_p):
            g_force[group[p]] += f[p]

    kit.compute_forces, kit.place_all, kit.sum_group_forces = compute_forces, place_all, sum_group_forces
