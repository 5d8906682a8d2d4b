"""Velocity Verlet for the particles, with the particle terms and prescribed motion.

A step of Δt from t to t_new = t + Δt: half-kick v += ½Δt F/m (and ω += ½Δt T/I), drift
x += Δt v (prescribed particles: placed on their path at t_new, velocity the step's mean), the
bond and pair forces of the new positions, half-kick. F is the bond (and pair) force sum plus
every particle term's force at the particle's present state. Plain loads and stores: one loop
iteration (one thread) owns a particle.
"""


import taichi as ti

vec = ti.types.vector(3, ti.f64)


def build_particle_updates(state, forces, prescribed_motion, gather=None, load3=None,
                           filters=()):
    """Taichi functions of one particle p, returned as a dict (forces: the particle terms'
    Taichi functions p -> (force N, torque N·m); prescribed_motion: a
    :class:`~tibpm.engine.prescribed.PrescribedMotion` or None):
    force_of(p) -> (bond force, torque) sums; kick_with(p, dt, fp, tp); open_step(p, dt, t_new,
    fp, tp) (the first half-kick and drift); gathered(p) (gather mode: the sum of its bonds'
    buffers); zero_sums(p); place(p, t) (prescribed particles to their path at t). filters:
    Taichi functions (p, force, torque) -> (force, torque) applied to the total before a kick."""
    x, v, f = state.x, state.v, state.f
    w, torque, inv_mass, inv_inertia = state.w, state.torque, state.inv_mass, state.inv_inertia
    rot = state.rotation
    moving = prescribed_motion is not None
    has_gather = gather is not None
    position = prescribed_motion.position if moving else None
    prescribed = prescribed_motion.prescribed if moving else None
    turning = moving and prescribed_motion.turning
    spin = prescribed_motion.spin if moving else None

    @ti.func
    def force_of(p):
        fp = f[p]
        tp = vec(0.0, 0.0, 0.0)
        if ti.static(rot):
            tp = torque[p]
        return fp, tp

    @ti.func
    def kick_with(p, dt, fp, tp):
        # fp, tp: the pair sums; the particle terms' forces at p's present state are added
        fe, te = fp, tp
        for k in ti.static(range(len(forces))):
            df, dtq = forces[k](p)
            fe += df
            te += dtq
        for k in ti.static(range(len(filters))):
            fe, te = filters[k](p, fe, te)
        v[p] = v[p] + (0.5 * dt * inv_mass[p]) * fe
        if ti.static(rot):
            w[p] = w[p] + (0.5 * dt * inv_inertia[p]) * te

    @ti.func
    def is_free(p):
        free = True
        if ti.static(moving):
            free = prescribed(p) == 0
        return free

    @ti.func
    def kick(p, dt, fp, tp):
        if is_free(p):
            kick_with(p, dt, fp, tp)

    @ti.func
    def open_step(p, dt, t_new, fp, tp):
        if is_free(p):
            kick_with(p, dt, fp, tp)
            x[p] = x[p] + dt * v[p]
        else:
            if ti.static(moving):
                x_new = position(p, t_new)
                v[p] = (x_new - x[p]) / dt
                x[p] = x_new
                if ti.static(turning and rot):
                    w[p] = spin(p)

    @ti.func
    def place(p, t):
        if ti.static(moving):
            if prescribed(p) == 1:
                x[p] = position(p, t)
                if ti.static(turning and rot):
                    w[p] = spin(p)

    @ti.func
    def zero_sums(p):
        f[p] = vec(0.0, 0.0, 0.0)
        if ti.static(rot):
            torque[p] = vec(0.0, 0.0, 0.0)

    @ti.func
    def gathered(p):
        fp = vec(0.0, 0.0, 0.0)
        tp = vec(0.0, 0.0, 0.0)
        if ti.static(has_gather):
            for e in range(gather.adj_start[p], gather.adj_start[p + 1]):
                code = gather.adj[e]
                b = code >> 1
                if code & 1 == 0:
                    fp += load3(gather.force, b)
                    if ti.static(rot):
                        tp += load3(gather.torque_i, b)
                else:
                    fp -= load3(gather.force, b)
                    if ti.static(rot):
                        tp += load3(gather.torque_j, b)
        return fp, tp

    return dict(force_of=force_of, kick=kick, open_step=open_step, place=place,
                zero_sums=zero_sums, gathered=gathered, is_free=is_free)
