"""The domains step's kernel (the plan: :mod:`tibpm.engine.step_paths.domain_plan`): n steps in
one launch on all threads; per step a sweep of the domains (bonds chunk by chunk, each chunk followed by the
particles it completes), a barrier, the halo particles, a barrier."""


import taichi as ti

from tibpm.engine.step_paths.spin import TASK_GRAIN

vec = ti.types.vector(3, ti.f64)


def build_domain_step(kit):
    barrier, open_phase, grab = kit.barrier, kit.open_phase, kit.grab
    force_of, kick, open_step, zero_sums = (kit.updates[k] for k in
                                            ("force_of", "kick", "open_step", "zero_sums"))
    bond_batch, state, sw = kit.bond_batch, kit.state, kit.domain_fields
    f, torque, rot = state.f, state.torque, state.rotation
    plan, n_tasks, n_particles = kit.domain_plan, kit.n_tasks, kit.n_particles
    p_chunk, batch, n_batches = kit.tuning.p_chunk, kit.batch, kit.n_batches
    n_domains, n_halo = plan.n_domains, len(plan.halo)
    n_pchunks = -(-n_particles // p_chunk)
    h_chunk = 256
    n_hchunks = -(-n_halo // h_chunk)
    batches_per_chunk = plan.chunk // batch
    domain_chunks, done_start, done = sw["domain_chunks"], sw["done_start"], sw["done"]
    halo, halo_start, cross_f, cross_t = sw["halo"], sw["halo_start"], sw["cross_f"], sw["cross_t"]

    @ti.func
    def advance(p, dt, t_new, close, open_next):
        # the closing half-kick of the step just computed (close) and (open_next) the next
        # step's half-kick and drift, the force sums cleared for its bonds
        fp, tp = force_of(p)
        if close:
            kick(p, dt, fp, tp)
        if open_next:
            open_step(p, dt, t_new, fp, tp)
            zero_sums(p)

    @ti.func
    def run_domain(d, dt, t_new, open_next):
        for k in range(domain_chunks[d], domain_chunks[d + 1]):
            for q in range(k * batches_per_chunk, ti.min((k + 1) * batches_per_chunk, n_batches)):
                bond_batch(q, dt, True)
            for e in range(done_start[k], done_start[k + 1]):
                advance(done[e], dt, t_new, True, open_next)

    @ti.func
    def halo_chunk(c, dt, t_new, open_next):
        for e in range(c * h_chunk, ti.min((c + 1) * h_chunk, n_halo)):
            p = halo[e]
            fp, tp = force_of(p)
            for slot in range(halo_start[e], halo_start[e + 1]):
                fp += cross_f[slot]
                if ti.static(rot):
                    tp += cross_t[slot]
            f[p] = fp
            if ti.static(rot):
                torque[p] = tp
            advance(p, dt, t_new, True, open_next)

    @ti.func
    def phase(kind: ti.template(), m, bar, task, dt, t_next, open_next):
        # phase m, its work handed out in pieces, ended by barrier bar: kind 0 the first
        # half-kick and drift of every particle (chunks), 1 the sweep of the domains, 2 the
        # halo particles (chunks)
        open_phase(m, task)
        pieces = ti.static([n_pchunks, n_domains, n_hchunks][kind])
        while True:
            c = grab(m)
            if c >= pieces:
                break
            if ti.static(kind == 0):
                for p in range(c * p_chunk, ti.min((c + 1) * p_chunk, n_particles)):
                    advance(p, dt, t_next, False, True)
            elif ti.static(kind == 1):
                run_domain(c, dt, t_next, open_next)
            else:
                halo_chunk(c, dt, t_next, open_next)
        barrier(bar)

    @ti.kernel
    def step_domains(dt: ti.f64, t0: ti.f64, n: ti.i32, bar0: ti.i64, phase0: ti.i64):
        # from a closed state at t0 (forces of the positions in f, torque): the first
        # half-kick and drift of all particles, then n steps of (domains, halo); phases
        # phase0 .. phase0 + 2n, barriers bar0 + 1 .. bar0 + 2n + 1
        for it in range(n_tasks * TASK_GRAIN):
            if it % TASK_GRAIN != 0:
                continue
            task = it // TASK_GRAIN
            phase(0, phase0, bar0 + 1, task, dt, t0 + dt, True)
            for k in range(n):
                t_next = t0 + (k + 2) * dt
                open_next = k < n - 1
                phase(1, phase0 + 1 + 2 * k, bar0 + 2 + 2 * k, task, dt, t_next, open_next)
                phase(2, phase0 + 2 + 2 * k, bar0 + 3 + 2 * k, task, dt, t_next, open_next)

    kit.step_domains = step_domains
