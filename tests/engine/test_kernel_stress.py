"""The kernel-stress term (a material's stress carried by the particles on their present
neighbours): its velocity gradient is exact for a linear velocity field, inside, at a free
surface and beside a mirror plane; a lubricated squeeze of an upper-convected Maxwell fluid
gives the plate force of the Lodge fluid of the same history at large strain, and holds the
volume; its stable step is that of the formula."""

import dataclasses

import numpy as np
import pytest

from tibpm.engine import Motion, Simulation
from tibpm.engine.terms.kernel_stress import KernelStress
from tibpm.laws import make_law
from tibpm.mechanics import kernel_formulas as formulas
from tibpm.mechanics import squeeze_theory as sq
from tibpm.sample.system import build_system

#: the gravity_flow Maxwell fluid (material moduli): G (Pa), μ (Pa·s)
G, MU = np.array([2000.0, 20000.0]), np.array([80.0, 30.0])


def lattice(n: int, side: float, jitter: float = 0.0, seed: int = 0):
    """A cubic lattice of n³ particles filling the cube [0, side]³ (spacing d = side/n, centres
    at d/2 from the faces), each moved by up to ``jitter`` × d; no bonds."""
    d = side / n
    g = np.arange(n) * d + d / 2
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x + jitter * d * np.random.default_rng(seed).uniform(-1, 1, x.shape)
    box = np.array([[-side] * 2 + [0.0], [2 * side] * 2 + [side]])
    system = build_system(x, np.full(len(x), d / 2), 1000.0, 1.0, box)
    empty = np.zeros(0, int)
    return dataclasses.replace(system, bond_i=empty, bond_j=empty, rest_length=np.zeros(0),
                               bond_radius=np.zeros(0)), d


def simulation(system, term, dt=1e-6, mass_scale=1.0):
    sim = Simulation(system, make_law("elastic", {"k": 1.0}), dt, terms=[term], serial_below=0)
    if mass_scale != 1.0:
        sim.set_masses(system.mass * mass_scale, system.inertia * mass_scale)
    return sim


@pytest.mark.parametrize("mirror, floor", [(False, 0.0), (True, 0.0), (False, 0.05),
                                           (True, 0.05)])
def test_velocity_gradient_is_exact_for_a_linear_field(taichi, mirror, floor):
    """v = L x on a jittered lattice: every particle's L_i equals L to round-off, the surface
    particles' too (the corrected gradient); with a fixed mirror plane at z = 0 a field
    symmetric about it (L_xz = L_zx = L_yz = L_zy = 0). With the moment floor θ = 0.05 too:
    the lattice's smallest moment eigenvalue is 0.097 A₀ (a jittered corner), so nothing is
    lifted and B is the plain inverse."""
    system, d = lattice(5, 5e-3, jitter=0.2)
    grad = np.array([[0.3, -1.1, 0.4], [0.7, 0.2, -0.5], [-0.6, 0.9, -0.8]])
    if mirror:
        grad[0, 2] = grad[2, 0] = grad[1, 2] = grad[2, 1] = 0.0
    mirrors = [((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), None)] if mirror else []
    term = KernelStress(G, MU / G, 1e5, 2.0 * d, d ** 3, mirrors=mirrors, moment_floor=floor)
    sim = simulation(system, term)
    sim.v.from_numpy(system.position @ grad.T)
    sim.compute_forces()
    measured = term.grad.to_numpy()
    assert np.max(np.abs(measured - grad)) < 1e-12 * np.abs(grad).max()
    dt = sim.dt
    assert np.allclose(term.log_j.to_numpy(), np.trace(grad) * dt, rtol=1e-12, atol=0)


def squeeze(n: int, gap_ratio: float, samples: int = 24, safety: float = 0.9, bulk=2e5,
            mirrors=True):
    """The lubricated squeeze of the fluid G, MU: an n³ cube 10 mm a side between mirror
    planes, the top one moving down at 2 mm/s to h/h₀ = gap_ratio, masses × 100; returns
    (h (S,) m, F (S,) N on the top plate, the Lodge F (S,) N, J (S, N))."""
    side, v = 10e-3, 2e-3
    system, d = lattice(n, side)
    planes = [((0, 0, 0), (0, 0, 1), None),
              ((0, 0, side), (0, 0, -1), Motion(velocity=(0, 0, -v)))] if mirrors else []
    term = KernelStress(G, MU / G, bulk, 2.0 * d, d ** 3, mirrors=planes)
    sim = simulation(system, term, mass_scale=100.0)
    duration = (1.0 - gap_ratio) * side / v
    steps = int(np.ceil(duration / (safety * term.stable_dt(sim))))
    sim.set_dt(duration / steps)
    t, force, ratio = [], [], []
    per = steps // samples
    for k in range(samples):
        sim.step(per if k < samples - 1 else steps - per * (samples - 1))
        t.append(sim.time)
        force.append(term.record(sim)["mirror_force"][0][1, 2])
        ratio.append(term.volume_ratio())
    t = np.asarray(t)
    h = side - v * t
    lodge = sq.plate_force(sq.lodge_stress(G, MU, 0.0, side, v, t), side ** 3, h)
    return h / side, np.asarray(force), lodge, np.asarray(ratio)


def test_squeeze_follows_the_lodge_fluid_at_large_strain(taichi):
    """F on the top plate against the Lodge fluid's from h/h₀ = 0.8 to 0.5 (Hencky strain
    0.69; the plate's start rings in the bulk mode, masses × 100, to about h/h₀ = 0.85 on this
    coarse lattice), on a 4³ lattice at 0.9 of the stable step: within 0.5 % (measured 0.17 %);
    every particle's volume within 0.15 % of rest (measured 0.05 %)."""
    ratio, force, lodge, j = squeeze(4, 0.5, safety=0.9)
    late = ratio <= 0.8
    err = np.abs(force[late] / lodge[late] - 1.0)
    assert err.max() < 5e-3, err
    assert np.abs(j - 1.0).max() < 1.5e-3


def test_stable_dt_is_the_formula(taichi):
    """The term's Δt is the root of Δt² (K + 4/3 Σ G_a min(1, λ_a/Δt)) = ρΔx² at the present
    masses: an arm faster than the step counts as a dashpot."""
    system, d = lattice(3, 3e-3)
    term = KernelStress([1e3, 1e7], [1.0, 1e-9], 1e5, 2.0 * d, d ** 3)
    sim = simulation(system, term, mass_scale=10.0)
    dt = term.stable_dt(sim)
    rho = system.mass[0] * 10.0 / d ** 3
    m = 1e5 + 4.0 / 3.0 * (1e3 + 1e7 * 1e-9 / dt)
    assert dt * dt * m == pytest.approx(rho * d * d, rel=1e-12)
    assert dt == pytest.approx(formulas.stable_dt(1e5, [1e3, 1e7], [1.0, 1e-9], [rho], [d ** 3]))
    stiff = formulas.stable_dt(1e5, [1e3, 1e7], [1.0, 1e-9], [rho], [d ** 3], 4.0)
    assert stiff == pytest.approx(np.sqrt(rho * d * d / (8.0 * 1e5)), rel=1e-12)


def test_arm_update_limits():
    """The arm update: an elastic arm adds 2GΔt D′ to the convected stress; an arm much faster
    than the step gives its dashpot's stress 2Gλ D′; a rigid rotation convects and relaxes."""
    grad = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    d_dev = 0.5 * (grad + grad.T)
    out = formulas.arm_update(np.zeros((3, 3)), grad, 100.0, 0.0, 1e-3)
    assert np.allclose(out, 2 * 100.0 * 1e-3 * d_dev, rtol=1e-14)
    out = formulas.arm_update(np.zeros((3, 3)), grad, 100.0, 1e-9, 1.0)
    assert np.allclose(out, 2 * 100.0 * 1e-9 * d_dev, rtol=1e-12)


def test_neighbours_follow_the_particles(taichi):
    """A lattice sheared ballistically (no stiffness: G = 0, K tiny) to a strain of 3: every
    particle's kernel neighbours are then those of the present positions within the support
    (a brute-force count), not those of the start."""
    from scipy.spatial import cKDTree

    system, d = lattice(5, 5e-3)
    support = 2.0 * d
    term = KernelStress([0.0], [1.0], 1e-12, support, d ** 3)
    sim = simulation(system, term, dt=1e-3)
    rate = 1.0   # 1/s
    sim.v.from_numpy(np.stack([rate * system.position[:, 2], 0 * system.position[:, 0],
                               0 * system.position[:, 0]], axis=1))
    sim.step(3000)   # γ = 3
    x = sim.x.to_numpy()
    nl = term.neighbours
    counts, partners = nl.count.to_numpy(), nl.partner.to_numpy()
    listed = {(i, int(partners[i, s])) for i in range(len(x)) for s in range(counts[i])
              if np.linalg.norm(x[i] - x[partners[i, s]]) < support}
    reach = support * (1 - 1e-9)   # pairs at the support itself (the lattice's 2d) have W = 0
    listed = {pair for pair in listed if np.linalg.norm(x[pair[0]] - x[pair[1]]) < reach}
    present = {(min(i, j), max(i, j)) for i, j in cKDTree(x).query_pairs(reach)}
    assert listed == present and len(present) > 0
    start = {(min(i, j), max(i, j)) for i, j in cKDTree(system.position).query_pairs(reach)}
    assert present != start


def test_stable_step_estimate_is_near_the_limit(taichi):
    """The squeeze at 0.9 of the estimate runs (the test above, volumes within 0.05 %); at
    1.3 × it the lattice's fastest mode grows until the particles fly apart (measured at 1.2 ×:
    max |J − 1| = 8e3): the estimate is within a factor 1.33 of the limit, on the safe side."""
    _, _, _, j = squeeze(4, 0.9, samples=8, safety=1.3)
    assert not np.abs(j - 1.0).max() < 0.5


def test_full_moment_is_the_lattice_sum():
    """A₀ = (2π/21) R³: the neighbour moment of a cubic lattice's inner particle (spacing d,
    R = 2d, V = d³) is 0.982 A₀ I, of a flat face's 0.49 A₀ across it."""
    d, support = 1.0, 2.0
    g = np.arange(-4, 5) * d
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)

    def moment(points):
        r = np.linalg.norm(points, axis=1)
        near = (r > 0) & (r < support)
        w = 20.0 * (1.0 - r[near] / support) ** 3 / support ** 2
        return np.einsum("k,ka,kb->ab", w, points[near], points[near])

    full = formulas.full_moment(support)
    assert np.allclose(moment(x) / full, 0.9823 * np.eye(3), atol=1e-4)
    face = np.linalg.eigvalsh(moment(x[x[:, 2] >= 0]) / full)
    assert face[0] == pytest.approx(0.4912, abs=1e-4)


def thread(n: int = 10, spacing: float = 1e-3, wobble: float = 0.1, seed: int = 1):
    """n particles 0.6 spacing apart on a line along x (a thread), each moved across it by up
    to wobble × spacing: a neighbour moment nearly singular across the line."""
    x = np.zeros((n, 3))
    x[:, 0] = np.arange(n) * 0.6 * spacing
    x[:, 1:] = wobble * spacing * np.random.default_rng(seed).uniform(-1, 1, (n, 2))
    box = np.array([[-5e-3] * 3, [n * spacing + 5e-3] + [5e-3] * 2])
    system = build_system(x, np.full(n, spacing / 2), 1000.0, 1.0, box)
    empty = np.zeros(0, int)
    return dataclasses.replace(system, bond_i=empty, bond_j=empty, rest_length=np.zeros(0),
                               bond_radius=np.zeros(0))


def test_moment_floor_bounds_a_threads_corrected_gradient(taichi):
    """A wobbly thread (A_i nearly singular across it): with θ = 0.1 every B_i is symmetric and
    at most 1/(θ A₀) (the plain inverse of the same thread reaches 3.7e4/A₀), and a
    stretch along the thread, v = a x e_x, is still measured, L_xx within 2 % of a."""
    d = 1e-3
    system = thread(spacing=d)
    full = formulas.full_moment(2.0 * d)
    norms = {}
    for floor in (0.0, 0.1):
        term = KernelStress(G, MU / G, 1e5, 2.0 * d, d ** 3, moment_floor=floor)
        sim = simulation(system, term)
        v = np.zeros((system.n_particles, 3))
        v[:, 0] = 0.5 * system.position[:, 0]
        sim.v.from_numpy(v)
        sim.compute_forces()
        b = term.moment.to_numpy()
        norms[floor] = np.abs(np.linalg.eigvalsh(0.5 * (b + b.transpose(0, 2, 1)))).max() * full
        if floor:
            assert np.abs(b - b.transpose(0, 2, 1)).max() < 1e-12 * np.abs(b).max()
            assert np.allclose(term.grad.to_numpy()[:, 0, 0], 0.5, rtol=0.02)
    assert norms[0.1] <= 10.0 * (1 + 1e-9), norms
    assert norms[0.0] > 1e3, norms


def test_core_repels_a_close_pair_elastically(taichi):
    """Two particles (no kernel stress: a pair does not span three dimensions) meeting head on
    at relative speed u from 0.6 spacing, core c = 0.5, κ = 0.5: they turn at c Δx − u √(μ/k)
    (μ = m/2, k = κ K Δx; u set for 0.3 Δx) and part at u (within 0.5 %)."""
    d, bulk = 1e-3, 1e5
    x = np.array([[0.0, 0.0, 0.0], [0.6 * d, 0.0, 0.0]])
    box = np.array([[-5e-3] * 3, [5e-3] * 3])
    system = dataclasses.replace(build_system(x, np.full(2, d / 2), 1000.0, 1.0, box),
                                 bond_i=np.zeros(0, int), bond_j=np.zeros(0, int),
                                 rest_length=np.zeros(0), bond_radius=np.zeros(0))
    term = KernelStress([0.0], [1.0], bulk, 2.0 * d, d ** 3, core=0.5)
    k, mu = 0.5 * bulk * d, 0.5 * float(system.mass[0])
    period = 2 * np.pi * np.sqrt(mu / k)
    u = 0.2 * d / np.sqrt(mu / k)
    sim = simulation(system, term, dt=period / 2000)
    sim.v.from_numpy(np.array([[u / 2, 0, 0], [-u / 2, 0, 0]]))
    gaps = []
    for _ in range(2500):
        sim.step(1)
        p = sim.x.to_numpy()
        gaps.append(p[1, 0] - p[0, 0])
    assert min(gaps) == pytest.approx(0.3 * d, rel=5e-3)
    assert gaps[-1] > 0.5 * d
    vel = sim.v.to_numpy()
    assert vel[1, 0] - vel[0, 0] == pytest.approx(u, rel=5e-3)


def test_core_does_nothing_while_the_particles_stay_apart(taichi):
    """On the jittered lattice (pairs at least 0.6 spacing apart) the forces with the core
    (c = 0.5) are those without it, to the last bit; its step limit at κ = 1/2 is the K-alone
    one, above the term's."""
    system, d = lattice(5, 5e-3, jitter=0.2)
    grad = np.array([[0.3, -1.1, 0.4], [0.7, 0.2, -0.5], [-0.6, 0.9, -0.8]])
    forces, steps = [], []
    for core in (0.0, 0.5):
        term = KernelStress(G, MU / G, 1e5, 2.0 * d, d ** 3, core=core)
        sim = simulation(system, term)
        sim.v.from_numpy(system.position @ grad.T)
        sim.compute_forces()
        forces.append(sim.f.to_numpy())
        steps.append(term.stable_dt(sim))
    assert np.array_equal(forces[0], forces[1]) and np.abs(forces[0]).max() > 0
    assert steps[0] == steps[1]


@pytest.mark.parametrize("memory", [True, False])
def test_number_density_bound_with_and_without_memory(taichi, memory):
    """A lattice at rest, number_density on: one inner particle moved 0.15 spacing towards a
    neighbour raises its number density, so its pressure rises (J ≤ S⁰/S); moved back, with
    density_memory J keeps the lower value (the rate J does not move at rest), without it J
    is the rate's, 1, and the stress is zero again; and under an expanding velocity field at
    rest (tr L > 0, the number density unchanged) the rate J rises, ln J = tr L Δt, while the
    J the pressure and the volumes take stays S⁰/S = 1."""
    system, d = lattice(5, 5e-3)
    term = KernelStress(G, MU / G, 1e5, 2.0 * d, d ** 3, number_density=True,
                        density_memory=memory)
    sim = simulation(system, term)
    sim.compute_forces()
    x = system.position.copy()
    p = int(np.argmin(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    moved = x.copy()
    moved[p, 0] += 0.15 * d
    sim.x.from_numpy(moved)
    sim.compute_forces()
    assert np.trace(term.sb.to_numpy()[p]) < 0          # compressed: σ = K ln(S⁰/S) I < 0
    sim.x.from_numpy(x)
    sim.compute_forces()
    log_j, sb = term.log_j.to_numpy(), term.sb.to_numpy()
    if memory:
        assert log_j[p] < -1e-3 and np.trace(sb[p]) < 0
    else:
        assert np.abs(log_j).max() == 0.0 and np.abs(sb).max() == 0.0
        sim.v.from_numpy(0.3 * (x - x.mean(axis=0)))
        sim.compute_forces()
        assert term.log_j.to_numpy()[p] == pytest.approx(0.9 * sim.dt, rel=1e-9)
        assert np.abs(term.volume_ratio() - 1.0).max() == 0.0
