"""All steps of a call in one launch on all CPU threads: one task per thread, the phases of a
step separated by spin barriers on a counter, work inside a phase handed out in chunks from a
per-phase counter (load balance). Saves the thread pool's wake-up and the launch of every loop
of every step. Used by the gather mode's spin path (:func:`build_spin_step`) and by the domains step
(:mod:`tibpm.engine.step_paths.domain_step`).

``sync`` (i64, 40 slots): barrier arrivals (slot 0), the chunk counters of three phases
(slots 8, 16, 24: 64 bytes apart, no false sharing), total spins at barriers (slot 32).
"""


import taichi as ti

#: Taichi's CPU backend hands out range-for iterations in tasks of 512 (its adaptive block
#: size, 512..1024 iterations), so task k is iteration 512 k; the probe at construction checks
#: that the tasks do run at once
TASK_GRAIN = 512
#: spins after which a barrier gives up and flags the error (a thread not running)
SPIN_LIMIT = 1 << 34


def build_sync(kit):
    """barrier(target), open_phase(m, task), grab(m) -> chunk index, and the probe kernel."""
    sync, sync_err, n_tasks = kit.sync, kit.sync_err, kit.n_tasks

    @ti.func
    def barrier(target):
        ti.atomic_add(sync[0], ti.i64(1))
        spins = ti.i64(0)
        while ti.atomic_add(sync[0], ti.i64(0)) < target * n_tasks:
            spins += 1
            if spins > ti.i64(SPIN_LIMIT):
                spins += ti.i64(1 << 50)  # flags the error to step()
                break
        ti.atomic_add(sync[32], spins)

    @ti.func
    def open_phase(m, task):
        # task 0 clears the chunk counter of phase m + 1 (last used by phase m - 2, which
        # every task has left)
        if task == 0:
            ti.atomic_min(sync[ti.i32(8 * (1 + (m + 1) % 3))], ti.i64(0))

    @ti.func
    def grab(m):
        return ti.i32(ti.atomic_add(sync[ti.i32(8 * (1 + m % 3))], ti.i64(1)))

    @ti.kernel
    def probe(limit: ti.i64):
        # do n_tasks tasks run at once? each waits (bounded) for all to arrive
        for it in range(n_tasks * TASK_GRAIN):
            if it % TASK_GRAIN != 0:
                continue
            ti.atomic_add(sync[0], ti.i64(1))
            spins = ti.i64(0)
            while ti.atomic_add(sync[0], ti.i64(0)) < n_tasks:
                spins += 1
                if spins > limit:
                    sync_err[None] = 1
                    break

    kit.barrier, kit.open_phase, kit.grab, kit.probe = barrier, open_phase, grab, probe


def build_spin_step(kit):
    """step_spin(dt, t0, n, close_first, bar0, phase0): n steps of (particles, bonds)."""
    barrier, open_phase, grab = kit.barrier, kit.open_phase, kit.grab
    n_tasks, n_particles, p_chunk = kit.n_tasks, kit.n_particles, kit.tuning.p_chunk
    b_chunk, n_batches, bond_batch = kit.tuning.b_chunk, kit.n_batches, kit.bond_batch
    end_kick, kick_drift, close_open = kit.end_kick, kit.kick_drift, kit.close_open
    gather = kit.mode == "gather"
    n_pchunks = -(-n_particles // p_chunk)
    n_bchunks = -(-n_batches // b_chunk)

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
                elif ti.static(gather):
                    close_open(p, dt, t_new, close)
                else:
                    if close:
                        end_kick(p, dt)
                    kick_drift(p, dt, t_new)

    @ti.kernel
    def step_spin(dt: ti.f64, t0: ti.f64, n: ti.i32, close_first: ti.i32, bar0: ti.i64,
                  phase0: ti.i64):
        for it in range(n_tasks * TASK_GRAIN):
            if it % TASK_GRAIN != 0:
                continue
            task = it // TASK_GRAIN
            m = phase0
            bar = bar0
            for k in range(n):
                t_new = t0 + (k + 1) * dt
                open_phase(m, task)
                particle_phase(m, dt, t_new, k > 0 or close_first != 0, False)
                m += 1
                bar += 1
                barrier(bar)
                open_phase(m, task)
                while True:
                    c = grab(m)
                    if c >= n_bchunks:
                        break
                    for q in range(c * b_chunk, ti.min((c + 1) * b_chunk, n_batches)):
                        bond_batch(q, dt, False)
                m += 1
                bar += 1
                barrier(bar)
            open_phase(m, task)
            particle_phase(m, dt, t0 + n * dt, True, True)

    kit.step_spin = step_spin
