"""The kernel-stress term: the material's stress carried by the particles, on neighbourhoods
that change with them (a continuum closure for flow at large strain; formulas in
:mod:`tibpm.mechanics.kernel_formulas`).

Every step, each particle i measures its velocity gradient L_i on its present neighbours j
within the support R (the Verlet list of :mod:`tibpm.engine.neighbour_list` with a fixed
cutoff), with the corrected kernel gradient (exact for a linear velocity field):

    L_i = [Σ_j V_j (v_j − v_i) ⊗ ∇_i W_ij] B_i,   B_i = [Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij]⁻¹,

W the Wendland C2 kernel of support R. It carries its volume ratio J_i (dJ/dt = J tr L) and,
per Maxwell arm a of the law (shear modulus G_a, Pa, relaxation time λ_a = μ_a/G_a, s; an
elastic arm λ = ∞), an upper-convected Maxwell extra stress τ_a (Pa):

    τ̇_a = L τ_a + τ_a Lᵀ − τ_a/λ_a + 2 G_a D′,   D′ the deviatoric rate of deformation,

and its stress is σ_i = K ln J_i I + Σ_a τ_a (K the bulk modulus, Pa). Pair i, j (both ways)
then carries the force f_i = V_i V_j (σ_i B_i + σ_j B_j) ∇_i W_ij (−f_i on j): the forces
whose power is minus the stress power Σ V_i σ_i : L_i, equal and opposite, exact for a
uniform stress. Neighbourhoods are the present ones, so particles may change neighbours
freely; no bond is needed.

``mirrors``: frictionless plane walls (lubricated plates) as symmetry planes: every particle
near one sees the mirror images of itself and of its neighbours (position, velocity, stress
reflected), so the material reaches the plane; the plane's force (N, on the wall) is the sum of
the image pairs' forces, recorded as ``mirror_force`` (M, 3). Each moves by its
:class:`~tibpm.engine.motion.Motion`.

``number_density``: J_i also bounded by the particles' number density, J_i ← min(J_i, S_i⁰/S_i)
every step, S_i = Σ_j V0_j W_ij (self included) on the present neighbours and S_i⁰ its value at
the first step. The rate J alone does not see particles that pair up or fill the gaps between
them (a non-affine rearrangement with tr L ≈ 0: a random column draining under gravity
compacts 5 % at unchanged J); the bound lets the pressure see it. One-sided, so a particle
whose neighbourhood thins (a free surface, a drop) keeps its rate J; the lower envelope of
S⁰/S fluctuating in the flow dilates the material by about 1 %. ``density_memory`` False:
J_i itself stays the rate's and the bounded J_p = min(J_i, S⁰/S) is the step's only: the
pressure K ln J_p, the volumes V0 J_p the sums weigh with and the recorded volume ratio. A
neighbour passing close then compresses a particle only while it is close (with the memory,
the default, J keeps the lower value after it has left: a ratchet that dilates the material);
where the rate J of a rearranging packing rises above S⁰/S (by ~5 % in the gravity discharge)
the pressure is the number density's, K ln(S⁰/S), both ways; where the neighbourhood thins (a
free surface) it stays the rate J's.

``moment_floor`` θ (default 0: the plain inverse): B_i the inverse of A_i = Σ_j V_j
(x_j − x_i) ⊗ ∇_i W_ij with A_i's eigenvalues lifted to at least θ A₀, A₀ = (2π/21) R³ the
moment of a full neighbourhood (A = A₀ I in the continuum). A is symmetric positive
semi-definite; a flat free surface has eigenvalues ≈ 0.5 A₀, an edge ≈ 0.37, a lattice corner
≈ 0.31, so with θ below those the gradient stays exact there, while a thread of particles (A
nearly singular) no longer amplifies its stress without bound (‖B‖ ≤ 1/(θ A₀)). B stays
symmetric, so the forces stay equal and opposite and their power minus the stress power.

``core`` c (default 0: none), ``core_stiffness`` κ: a short-range repulsion between the
term's particles, f = k (c Δx − r) on each along the pair's line when r < c Δx (Δx the pair's
mean spacing V0^(1/3), k = κ K Δx, N/m; energy ½ k (c Δx − r)²), so that particles cannot
pair up or pass through each other; it does nothing while they stay c Δx apart.

Particles whose neighbourhood does not span three dimensions (fewer than four neighbours, e.g.
a particle flying alone) carry no stress until it does again; with ``moment_floor`` > 0 they
carry it with the lifted B (every particle with a neighbour).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.engine.fields import FieldGroup
from tibpm.engine.motion import Motion, MotionFields
from tibpm.engine.neighbour_list import NeighbourList
from tibpm.engine.terms.base import ForceTerm
from tibpm.laws.params import plain
from tibpm.mechanics import kernel_formulas as formulas

vec = ti.types.vector(3, ti.f64)
mat = ti.types.matrix(3, 3, ti.f64)


class KernelStress(ForceTerm):
    """shear_moduli (A,) Pa and relaxation_times (A,) s of the Maxwell arms (inf: an elastic
    arm); bulk_modulus K (Pa); support: the kernel's support radius R (m); reference_volume
    (N,) or scalar m³: each particle's share of the material's volume at rest; mirrors: a list
    of (point (3,) m, normal (3,) pointing into the material, Motion or None) symmetry
    planes; skin (m): the Verlet skin (default R/10); max_partners: neighbour slots a particle
    (its partners j > i); number_density: bound J by the number density, density_memory: J
    set to the bound (True) or the bounded J_p the step's only (False); moment_floor θ (1,
    of the full-neighbourhood moment), core c (1, of the spacing) and core_stiffness κ (1, of
    K Δx): the regularised gradient and the repulsive core (module text)."""

    name = "kernel_stress"
    pair_loop = True

    def __init__(self, shear_moduli, relaxation_times, bulk_modulus: float, support: float,
                 reference_volume, mirrors=(), skin: float | None = None,
                 max_partners: int = 64, max_steps: int = 50, number_density: bool = False,
                 density_memory: bool = True, moment_floor: float = 0.0, core: float = 0.0,
                 core_stiffness: float = 0.5):
        g = np.atleast_1d(np.asarray(shear_moduli, float))
        lam = np.atleast_1d(np.asarray(relaxation_times, float))
        if g.shape != lam.shape or g.size == 0:
            raise ValueError(f"kernel_stress: shear_moduli {g.tolist()} and relaxation_times "
                             f"{lam.tolist()}: expected one relaxation time per arm")
        if np.any(~np.isfinite(g)) or np.any(g < 0) or np.any(~(lam > 0)):
            raise ValueError(f"kernel_stress: shear_moduli {g.tolist()} Pa (expected ≥ 0) and "
                             f"relaxation_times {lam.tolist()} s (expected > 0, inf: elastic)")
        for name, value in (("bulk_modulus", bulk_modulus), ("support", support)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"kernel_stress {name} = {plain(value)!r}: expected a positive "
                                 "number (Pa, m)")
        self.shear_moduli, self.relaxation_times = g, lam
        self.bulk_modulus, self.support = float(bulk_modulus), float(support)
        self.reference_volume = np.asarray(reference_volume, float)
        self.mirrors = [(np.asarray(p, float), np.asarray(n, float) / np.linalg.norm(n),
                         m or Motion()) for p, n, m in mirrors]
        self.skin = float(skin) if skin is not None else 0.1 * self.support
        self.max_partners, self.max_steps = int(max_partners), int(max_steps)
        self.number_density, self.density_memory = bool(number_density), bool(density_memory)
        for name, value, hi in (("moment_floor", moment_floor, 1.0), ("core", core, 1.0),
                                ("core_stiffness", core_stiffness, np.inf)):
            if not 0 <= value < hi:
                raise ValueError(f"kernel_stress {name} = {plain(value)!r}: expected a number "
                                 f"in [0, {hi:g}) (dimensionless)")
        if core > 0 and not core_stiffness > 0:
            raise ValueError(f"kernel_stress core_stiffness = {plain(core_stiffness)!r} with "
                             f"core = {plain(core)!r}: expected a positive number (of K Δx)")
        self.moment_floor, self.core = float(moment_floor), float(core)
        self.core_stiffness = float(core_stiffness)

    # ------------------------------------------------------------------ fields
    def allocate(self, sim):
        system = sim.system
        n, a, m = system.n_particles, len(self.shear_moduli), max(1, len(self.mirrors))
        v0 = np.broadcast_to(self.reference_volume, (n,)).astype(float)
        if np.any(~(v0 > 0)):
            raise ValueError(f"kernel_stress reference_volume: {int(np.sum(~(v0 > 0)))} "
                             "particles with a volume ≤ 0 m³")
        self.v0_host = v0.copy()
        self.neighbours = NeighbourList(system, self.skin, self.max_partners, self.max_steps,
                                        exclude_bonds=False, cutoff=self.support, width=1)
        group = FieldGroup()
        self.v0 = group.field(ti.f64, n)
        self.log_j = group.field(ti.f64, n)          # ln J_i
        self.log_v = group.field(ti.f64, n)          # ln J_p: the pressure's and volumes' J
        self.grad = group.field(ti.f64, n, (3, 3))   # Σ V_j (v_j − v_i) ⊗ ∇W, then L_i
        self.moment = group.field(ti.f64, n, (3, 3))  # Σ V_j (x_j − x_i) ⊗ ∇W, then B_i
        self.sb = group.field(ti.f64, n, (3, 3))     # σ_i B_i
        self.density_sum = group.field(ti.f64, n)    # S_i = Σ_j V0_j W_ij (self included)
        self.density_sum0 = group.field(ti.f64, n)   # S_i at the first step (0: not yet)
        self.tau = group.field(ti.f64, (n, a), (3, 3))
        self.arms = group.field(ti.f64, (a, 2))      # G_a, λ_a
        self.k = group.field(ti.f64, ())
        self.point0 = group.field(ti.f64, m, 3)
        self.normal = group.field(ti.f64, m, 3)
        self.at = group.field(ti.f64, m, 3)
        self.velocity = group.field(ti.f64, m, 3)
        self.force = group.field(ti.f64, m, 3)
        group.finalize()
        self.store = MotionFields(m, any(mo.has_table for _, _, mo in self.mirrors)).allocate()
        for k, (p, nrm, motion) in enumerate(self.mirrors):
            self.point0[k], self.normal[k] = p.tolist(), nrm.tolist()
            self.store.write(k, motion)
        self.arms.from_numpy(np.stack([self.shear_moduli,
                                       np.where(np.isinf(self.relaxation_times), 0.0,
                                                self.relaxation_times)], axis=1))
        self.k[None] = self.bulk_modulus
        self.v0.from_numpy(v0)
        self.reset(sim)

    def reset(self, sim):
        self.log_j.fill(0.0)
        self.log_v.fill(0.0)
        self.tau.fill(0.0)
        self.sb.fill(0.0)
        self.force.fill(0.0)
        self.density_sum.fill(0.0)
        self.density_sum0.fill(0.0)
        self.neighbours.clear()

    def pair_count(self) -> int:
        return self.neighbours.n

    # ------------------------------------------------------------------ kernels
    def _geometry(self, sim):
        """The Taichi functions the two passes share: the kernel gradient and the images."""
        support = self.support
        n_m = len(self.mirrors)
        at, normal, velocity = self.at, self.normal, self.velocity

        @ti.func
        def kernel_gradient(d):
            """∇_i W(x_i − x_j) for d = x_i − x_j (unnormalised Wendland C2; the constant
            cancels against B)."""
            q = d.norm() / support
            g = vec(0.0, 0.0, 0.0)
            if q < 1.0:
                g = -20.0 * (1.0 - q) ** 3 / (support * support) * d
            return g

        @ti.func
        def kernel_value(d):
            """W(x_i − x_j) (unnormalised Wendland C2, W(0) = 1)."""
            q = d.norm() / support
            w = 0.0
            if q < 1.0:
                w = (1.0 - q) ** 4 * (1.0 + 4.0 * q)
            return w

        @ti.func
        def image(k, x, v):
            """(x′, v′, M): the mirror image in plane k of a particle at x moving at v, and the
            reflection M = I − 2 n nᵀ."""
            nrm = normal[k]
            refl = ti.Matrix.identity(ti.f64, 3) - 2.0 * nrm.outer_product(nrm)
            x_img = x - 2.0 * (x - at[k]).dot(nrm) * nrm
            v_img = v - 2.0 * (v - velocity[k]).dot(nrm) * nrm
            return x_img, v_img, refl

        @ti.func
        def near(k, x):
            return (x - at[k]).dot(normal[k]) < support

        self._kernel_value = kernel_value
        return kernel_gradient, image, near, n_m

    def _built_neighbours(self, sim):
        if not hasattr(self.neighbours, "separation"):
            self.neighbours.build(sim.particles, sim.space)
        return self.neighbours

    def step_begin(self, sim):
        state, nl = sim.particles, self._built_neighbours(sim)
        n = sim.system.n_particles
        x, v = state.x, state.v
        partner, count, separation = nl.partner, nl.count, nl.separation
        v0, log_j, grad, moment, sb, tau, arms, kf = (self.v0, self.log_j, self.grad,
                                                     self.moment, self.sb, self.tau, self.arms,
                                                     self.k)
        log_v = self.log_v
        n_arms = len(self.shear_moduli)
        kernel_gradient, image, near, n_m = self._geometry(sim)
        place = self.store.placement_func(self.point0, self.at, self.velocity)
        force = self.force
        update = formulas.taichi_arm_update()
        kernel_value = self._kernel_value
        dsum, dsum0 = self.density_sum, self.density_sum0
        bound, memory = self.number_density, self.density_memory
        floor = self.moment_floor
        full = formulas.full_moment(self.support)

        @ti.func
        def lifted_inverse(a):
            """B = (A + Σ_k max(0, θ − λ_k) q_k q_kᵀ)⁻¹ on A/A₀ (eigenvalues λ_k, vectors q_k),
            so exactly A⁻¹ where no eigenvalue is below θ A₀."""
            s = 0.5 * (a + a.transpose()) / full
            ev, q = ti.sym_eig(s, ti.f64)
            for k in ti.static(range(3)):
                lift = ti.max(0.0, floor - ev[k])
                qk = vec(q[0, k], q[1, k], q[2, k])
                s += lift * qk.outer_product(qk)
            return s.inverse() / full

        @ti.func
        def add_image_sums(i, j):
            # the images in every mirror of j, seen by i
            for k in ti.static(range(n_m)):
                if near(k, x[i]) and near(k, x[j]):
                    xj, vj, _ = image(k, x[j], v[j])
                    g = kernel_gradient(x[i] - xj)
                    vol = v0[j] * ti.exp(log_v[j])
                    moment[i] += vol * (xj - x[i]).outer_product(g)
                    grad[i] += vol * (vj - v[i]).outer_product(g)

        @ti.func
        def begin(t_new, dt):
            for k in range(n_m):
                place(k, t_new, dt)
                force[k] = vec(0.0, 0.0, 0.0)
            for i in range(n):
                grad[i] = mat(0.0)
                moment[i] = mat(0.0)
                dsum[i] = v0[i]
            for i in range(n):
                vol_i = v0[i] * ti.exp(log_v[i])
                for s in range(count[i]):
                    j = partner[i, s]
                    d = separation(i, j)           # x_i − x_j
                    g = kernel_gradient(d)
                    vol_j = v0[j] * ti.exp(log_v[j])
                    dx, dv = -d, v[j] - v[i]
                    moment[i] += vol_j * dx.outer_product(g)
                    moment[j] += vol_i * dx.outer_product(g)
                    grad[i] += vol_j * dv.outer_product(g)
                    grad[j] += vol_i * dv.outer_product(g)
                    if ti.static(bound):
                        w = kernel_value(d)
                        dsum[i] += v0[j] * w
                        dsum[j] += v0[i] * w
                    if ti.static(n_m > 0):
                        add_image_sums(i, j)
                        add_image_sums(j, i)
                if ti.static(n_m > 0):
                    add_image_sums(i, i)
            for i in range(n):
                a = moment[i]
                scale = (a[0, 0] + a[1, 1] + a[2, 2]) / 3.0
                b = mat(0.0)
                lg = mat(0.0)
                if ti.static(floor > 0.0):
                    if scale > 0.0:
                        b = lifted_inverse(a)
                        lg = grad[i] @ b
                elif scale > 0.0 and ti.abs(a.determinant()) > 1e-6 * scale ** 3:
                    b = a.inverse()
                    lg = grad[i] @ b
                log_j[i] += (lg[0, 0] + lg[1, 1] + lg[2, 2]) * dt
                log_p = log_j[i]
                if ti.static(bound):
                    if dsum0[i] == 0.0:
                        dsum0[i] = dsum[i]
                    log_p = ti.min(log_p, ti.log(dsum0[i] / dsum[i]))
                    if ti.static(memory):
                        log_j[i] = log_p
                log_v[i] = log_p
                stress = kf[None] * log_p * ti.Matrix.identity(ti.f64, 3)
                for q in range(n_arms):
                    tau[i, q] = update(tau[i, q], lg, arms[q, 0], arms[q, 1], dt)
                    stress += tau[i, q]
                sb[i] = stress @ b
                grad[i] = lg
                moment[i] = b

        return begin

    def pair_force(self, sim):
        state, nl = sim.particles, self._built_neighbours(sim)
        x, f = state.x, state.f
        partner, count, separation = nl.partner, nl.count, nl.separation
        v0, log_v, sb, force = self.v0, self.log_v, self.sb, self.force   # ln J of the volumes
        kernel_gradient, image, near, n_m = self._geometry(sim)
        core, kf = self.core, self.k
        core_k = self.core_stiffness

        @ti.func
        def core_force(i, j, d):
            """The repulsive core's force on i from j (d = x_i − x_j), zero beyond c Δx."""
            dx = 0.5 * (v0[i] ** (1.0 / 3.0) + v0[j] ** (1.0 / 3.0))
            r = d.norm()
            fc = vec(0.0, 0.0, 0.0)
            if r < core * dx and r > 0.0:
                fc = core_k * kf[None] * dx * (core * dx - r) / r * d
            return fc

        @ti.func
        def image_force(i, j, k):
            # on i from the image of j in plane k (the plane takes the reaction)
            fk = vec(0.0, 0.0, 0.0)
            if near(k, x[i]) and near(k, x[j]):
                xj, _, refl = image(k, x[j], state.v[j])
                g = kernel_gradient(x[i] - xj)
                vv = v0[i] * ti.exp(log_v[i]) * v0[j] * ti.exp(log_v[j])
                fk = vv * (sb[i] + refl @ sb[j] @ refl) @ g
            return fk

        @ti.func
        def pair(i, dt):
            vol_i = v0[i] * ti.exp(log_v[i])
            f_i = vec(0.0, 0.0, 0.0)
            react = ti.Matrix.zero(ti.f64, max(n_m, 1), 3)   # the planes' reactions, row k
            for s in range(count[i]):
                j = partner[i, s]
                d = separation(i, j)
                g = kernel_gradient(d)
                fij = vol_i * v0[j] * ti.exp(log_v[j]) * (sb[i] + sb[j]) @ g
                if ti.static(core > 0.0):
                    fij += core_force(i, j, d)
                f_i += fij
                f_j = -fij
                for k in ti.static(range(n_m)):
                    a, b = image_force(i, j, k), image_force(j, i, k)
                    f_i += a
                    f_j += b
                    for c in ti.static(range(3)):
                        react[k, c] += a[c] + b[c]
                f[j] += f_j
            for k in ti.static(range(n_m)):
                a = image_force(i, i, k)
                f_i += a
                for c in ti.static(range(3)):
                    force[k][c] -= react[k, c] + a[c]
            f[i] += f_i

        return pair

    def before_launch(self, sim, n: int) -> int:
        return self.neighbours.steps_allowed(n, sim.dt)

    # ------------------------------------------------------------------ host
    def stable_dt(self, sim) -> float:
        """Δt (s) at which a longitudinal wave crosses the smallest particle spacing
        (:func:`tibpm.mechanics.kernel_formulas.stable_dt`), the present (maybe scaled) masses."""
        density = np.asarray(sim.mass, float) / self.v0_host
        return formulas.stable_dt(self.bulk_modulus, self.shear_moduli,
                                  self.relaxation_times, density, self.v0_host,
                                  self.core_stiffness if self.core > 0 else 0.0)

    def volume_ratio(self) -> np.ndarray:
        """J_i (N,): each particle's volume over its volume at rest (with number_density and
        no density_memory the bounded J_p, the one its volume and pressure take)."""
        return np.exp(self.log_v.to_numpy())

    def record(self, sim) -> dict:
        return {"mirror_force": (self.force.to_numpy()[:len(self.mirrors)], "N",
                                 "force of the material on each mirror plane"),
                "volume_ratio": (self.volume_ratio(), "1", "particle volume over its volume at "
                                                          "rest J")}

    def describe(self) -> str:
        arms = ", ".join(f"G = {g:g} Pa, λ = {t:g} s" for g, t in
                         zip(self.shear_moduli, self.relaxation_times))
        return (f"kernel_stress: upper-convected Maxwell arms ({arms}), K = "
                f"{self.bulk_modulus:g} Pa, on neighbours within {self.support:g} m (Wendland "
                f"C2, corrected gradient)"
                + (f", {len(self.mirrors)} mirror planes" if self.mirrors else "")
                + ((", J bounded by the number density" if self.density_memory else
                    ", the pressure bounded by the number density") if self.number_density
                   else "")
                + (f", moment eigenvalues ≥ {self.moment_floor:g} × (2π/21) R³"
                   if self.moment_floor > 0 else "")
                + (f", repulsive core below {self.core:g} × the spacing (k = "
                   f"{self.core_stiffness:g} K Δx)" if self.core > 0 else ""))
