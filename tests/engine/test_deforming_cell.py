"""The deforming periodic cell (tibpm.engine.cell) against closed forms.

Facts checked, on a fully periodic cubic lattice (area-matched bonds, law modulus k):
- the particles follow the cell exactly: x = (I + E(t)) X to round-off, for a sine and for a
  piecewise-linear table (the affine acceleration D_n of the central difference);
- simple shear γ(t) = γ0 sin ωt: the symmetric virial shear stress is (α/2) k γ (physics.md,
  "Micro to macro": free rotations) within 0.2 % — this needs the image velocity dH/dt m in the
  tangential increment of the bonds across the boundary (without it the factor is wrong);
- volumetric strain held at ε (a ramp table): σ_aa = k ε (C11 = 1, C12 = 0), within 0.2 %;
- the serial and the thread-pool step paths give the same state to rounding.
"""

import numpy as np
import pytest

RADIUS = 0.5e-3     # m
K = 1.0e5           # Pa, elastic law modulus
TOL = 1e-7          # measured 1.8e-8 (shear factor, α = 0.3), 2e-13 (uniaxial stress)


def _lattice():
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    x, r, box = cubic_lattice([3, 3, 3], RADIUS)
    return build_system(x, r, 1000.0, 1.05, box, (True, True, True))


def _run(system, rows, alpha, n_steps, every, dt_fraction=0.3):
    from tibpm.engine import DeformingCell, Simulation
    from tibpm.laws import make_law
    from tibpm.mechanics.stable_dt import critical_time_step

    law = make_law("elastic", {"k": K})
    dt = dt_fraction * critical_time_step(system, law, alpha=alpha)
    cell = DeformingCell(rows)
    sim = Simulation(system, law, dt, alpha=alpha, space=cell)
    samples = []

    def sample(s):
        samples.append((s.time, cell.stress(s), s.x.to_numpy()))

    sim.run(n_steps if n_steps else 1, every, sample)
    return sim, cell, samples


@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_simple_shear_sine_gives_alpha_over_two(taichi, alpha):
    from tibpm.engine import Motion
    from tibpm.laws import make_law
    from tibpm.mechanics.stable_dt import critical_time_step

    system = _lattice()
    dt = 0.3 * critical_time_step(system, make_law("elastic", {"k": K}), alpha=alpha)
    omega, gamma0 = 0.01 / dt, 1e-4               # 2π/0.01 ≈ 630 steps a period
    n = int(round(2 * 2 * np.pi / omega / dt))    # two periods
    sim, cell, samples = _run(system, {0: Motion(amplitude=(0.0, gamma0, 0.0), omega=omega)},
                              alpha, n, 10)
    t = np.array([s[0] for s in samples])
    shear = np.array([0.5 * (s[1][0, 1] + s[1][1, 0]) for s in samples])
    basis = np.stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)], 1)
    a, b, _ = np.linalg.lstsq(basis, shear, rcond=None)[0]
    assert abs(a / (K * gamma0) / (alpha / 2) - 1) < TOL, (alpha, a / (K * gamma0))  # measured 1.8e-8
    assert abs(b) < TOL * abs(a)
    x0 = system.position
    for time, _, x in samples:
        e = cell.gradient(time)
        assert np.abs(x - (x0 + x0 @ e.T)).max() < 1e-12 * RADIUS


def test_volumetric_ramp_hold_table(taichi):
    from tibpm.engine import Motion

    system = _lattice()
    eps, t1 = 2e-4, 2e-3                               # strain, ramp time (s)
    rows = {a: Motion(table_times=(0.0, t1), table_values=[[0.0] * 3, [eps * (b == a)
                                                                        for b in range(3)]])
            for a in range(3)}
    sim, cell, samples = _run(system, rows, 1.0, 0, 1)
    n = int(np.ceil(1.5 * t1 / sim.dt))
    sim.run(n, n)
    sigma = cell.stress(sim)
    x0 = system.position
    assert np.abs(sim.x.to_numpy() - x0 * (1 + eps)).max() < 1e-12 * RADIUS
    # Cauchy stress of the stretched lattice: the bond force k(A/L)·εL over the present face
    # (1 + ε)² and the present length (1 + ε): σ = k ε/(1 + ε)² (area-matched, πR_b² = L²)
    expected = K * eps / (1 + eps) ** 2
    for a in range(3):
        assert abs(sigma[a, a] / expected - 1) < TOL, sigma     # measured 2.1e-13
    assert np.abs(sigma - np.diag(np.diag(sigma))).max() < 1e-9 * expected


def test_cell_rejects_a_start_away_from_zero_and_a_box_not_periodic(taichi):
    from tibpm.engine import DeformingCell, Motion, Simulation
    from tibpm.laws import make_law
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    with pytest.raises(ValueError, match="E\\(0\\)"):
        DeformingCell({0: Motion(amplitude=(0.0, 1e-3, 0.0), omega=1.0, phase=1.0)})
    x, r, box = cubic_lattice([3, 3, 3], RADIUS)
    system = build_system(x, r, 1000.0, 1.05, box, (True, True, False))
    with pytest.raises(ValueError, match="periodic"):
        Simulation(system, make_law("elastic", {"k": K}), 1e-6,
                   space=DeformingCell({0: Motion(amplitude=(0, 1e-4, 0), omega=1.0)}))


def test_thread_pool_path_matches_the_serial_path(taichi):
    # the cell's step beginning runs in both paths that take it (serial, thread pool)
    from tibpm.engine import DeformingCell, Motion, Simulation
    from tibpm.laws import make_law

    system = _lattice()
    law = make_law("maxwell", {"k": [1e5], "mu": [10.0], "k_e": 1e4})
    results = []
    for serial_below in (10 ** 6, 0):
        cell = DeformingCell({0: Motion(amplitude=(0.0, 1e-3, 0.0), omega=300.0)})
        sim = Simulation(system, law, 2e-6, space=cell, serial_below=serial_below)
        sim.step(400)
        results.append((sim.serial, cell.stress(sim), sim.x.to_numpy()))
    (s1, sig1, x1), (s2, sig2, x2) = results
    assert s1 and not s2
    assert np.abs(sig1 - sig2).max() < 1e-10 * np.abs(sig1).max()
    assert np.abs(x1 - x2).max() < 1e-12 * RADIUS
