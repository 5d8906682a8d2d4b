"""Bond histories are frame indifferent: the shear force and bending moment of a
bond turn with the bond, by the change of its axis *and* by the pair's mean spin about it.

Both samples are driven kinematically (every particle prescribed), so the only forces are the
preloads the histories hold; in the co-rotating frame they must not change. Turning by the
change of axis alone leaves a pair spun about its own axis with its shear force fixed in the
lab frame: wrong by 2 sin(θ/2) = 49.5 % after θ = 0.5 rad.
"""

import math

import numpy as np

from tibpm.engine import Motion, Simulation
from tibpm.laws import make_law
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

K = 1.0e6
ALPHA = 0.4


def rotation(axis, theta):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx


def preloaded(system, spin, center, rng, strain=1e-2):
    """A Simulation of ``system`` with every particle turning at ``spin`` about ``center``,
    its bonds preloaded: stretched by a random affine strain of size ``strain`` and holding
    random shear forces and bending and twisting moments of the same size."""
    system.group[:] = 1
    law = make_law("elastic", {"k": K})
    sim = Simulation(system, law, 1e-6, alpha=ALPHA, tangential=True, moments=True,
                     motions={1: Motion(spin=tuple(spin), center=tuple(center))})
    x_pre = system.position @ (np.eye(3) + strain * rng.uniform(-1, 1, (3, 3))).T
    sim.particles.x_ref.from_numpy(x_pre)
    sim.x.from_numpy(x_pre)
    sim._init_axis_kernel()
    nb, lay = system.n_bonds, sim.layout
    for name in ("tangential", "bending"):
        sim.set_history_vectors(name, rng.normal(0.0, strain * K, (nb, 3)))
    hist = sim.hist.to_numpy()
    hist[:nb, lay["twisting"]] = rng.normal(0.0, strain * K, nb)
    sim.hist.from_numpy(hist)
    sim.compute_forces()  # the stretch enters the normal channel (nothing moves)
    sim.w.from_numpy(np.tile(np.asarray(spin, float), (system.n_particles, 1)))
    return sim


def elastic_energy(sim) -> float:
    """Σ over bonds and channels of ½ g s²/k (J): g the channel's geometry factor."""
    s, lay, nb = sim.system, sim.layout, sim.system.n_bonds
    h = sim.hist.to_numpy()[:nb]
    g_n = np.pi * s.bond_radius ** 2 / s.rest_length
    g_b = g_n * 0.25 * s.bond_radius ** 2
    sq = lambda name: np.sum(sim.history_vectors(name)[:, 0] ** 2, 1)  # noqa: E731
    return float(np.sum(0.5 / K * (g_n * h[:, lay["normal"]] ** 2 + ALPHA * g_n * sq("tangential")
                                   + g_b * sq("bending") + 2 * ALPHA * g_b * h[:, lay["twisting"]] ** 2)))


def co_rotating_drift(sim, turn, run):
    """Largest change of any bond's force and torques in the co-rotating frame, relative to
    the largest of them at the start, after ``run()``; and the relative energy change."""
    before, e0 = sim.bond_forces(), elastic_energy(sim)
    run()
    after, e1 = sim.bond_forces(), elastic_energy(sim)
    worst = 0.0
    for key in ("force", "torque_i", "torque_j"):
        back = after[key] @ turn  # R^T applied to each row
        scale = np.abs(before[key]).max()
        assert scale > 0.0
        worst = max(worst, np.abs(back - before[key]).max() / scale)
    return worst, abs(e1 - e0) / e0


def test_pair_spun_about_its_axis_keeps_its_preload_in_the_turning_frame(taichi):
    """Two particles bonded along x, preloaded in shear, bending and twist, spun rigidly by
    0.5 rad about the bond axis in 2000 steps: forces and moments turn with them to 1e-6."""
    r = 0.5e-3
    x = np.array([[0.0, 0, 0], [2 * r, 0, 0]])
    system = build_system(x, [r, r], 1000.0, 1.05, np.array([[-r] * 3, [3 * r, r, r]]))
    n, theta = 2000, 0.5
    spin = np.array([theta / (n * 1e-6), 0.0, 0.0])
    sim = preloaded(system, spin, x.mean(0), np.random.default_rng(1))
    drift, energy = co_rotating_drift(sim, rotation(spin, theta), lambda: sim.step(n))
    print(f"co-rotating drift {drift:.3g}, energy change {energy:.3g}")
    # bound: round-off over the rotation's steps (measured drift 2.6e-9 and 1.2e-8, energy
    # change 8.1e-12 and 5.7e-11)
    assert drift < 5e-8, (drift, energy)
    assert energy < 5e-10, (drift, energy)


def test_tumbling_cluster_keeps_every_bond_preload_in_the_turning_frame(taichi):
    """A random bonded cluster (>= 50 particles) tumbling rigidly about a random axis for 3
    turns (1e-4 rad a step): every bond's force and moments in the co-rotating frame constant to
    1e-6 of the largest, the elastic energy to 1e-6."""
    size = np.array([1.6e-3, 1.6e-3, 1.6e-3])
    x, rad, _ = random_packing(size, 0.5, 0.2e-3, 0.02e-3, seed=4)
    system = build_system(x, rad, 1000.0, 1.1, np.array([np.zeros(3), size]))
    assert system.n_particles >= 50 and system.n_bonds >= 100
    rng = np.random.default_rng(2)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    dt, per_step, turns = 1e-6, 1e-4, 3
    n = int(round(turns * 2 * math.pi / per_step))
    spin = axis * per_step / dt
    sim = preloaded(system, spin, x.mean(0), rng)
    drift, energy = co_rotating_drift(sim, rotation(axis, n * per_step), lambda: sim.step(n))
    print(f"co-rotating drift {drift:.3g}, energy change {energy:.3g}")
    # bound: round-off over the rotation's steps (measured drift 2.6e-9 and 1.2e-8, energy
    # change 8.1e-12 and 5.7e-11)
    assert drift < 5e-8, (drift, energy)
    assert energy < 5e-10, (drift, energy)
