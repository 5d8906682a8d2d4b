"""The nodal-volume term against its analytic answers: the tessellation tiles the
periodic cell and conserves its volume, J − 1 = tr ε under an affine strain, forces = −∂U/∂x
(numpy and Taichi), the static oracle's closed forms on the cubic lattice, ν = 0.49 reached on
a random packing with the shear modulus nearly unchanged, serial = pool, and the stable step at
ν = 0.49 (bounded at 0.95 of the estimate for 1e5 steps, caught at 1.1)."""

import dataclasses

import numpy as np
import pytest
from factories import periodic_cubic, periodic_random
from term_checks import assert_bounded_or_caught, assert_serial_and_pool_agree

from tibpm.mechanics import node_volumes as nv
from tibpm.engine import NodalVolume, Simulation
from tibpm.laws import make_law

K_BOND = 1.0e6


@pytest.mark.parametrize("make", [periodic_random, periodic_cubic])
def test_tessellation_tiles_and_conserves_the_cell_volume(make):
    """Σ v0 = cell volume to 1e-12; after a random periodic displacement Σ v = cell volume to
    1e-12 (conservation); an affine volumetric strain ε gives J − 1 = (1 + ε)³ − 1 at every node to 1e-8."""
    system = make()
    tets = nv.tetrahedra(system)
    cell = float(np.prod(system.box_size))
    assert abs(tets.node_volume0.sum() / cell - 1) < 1e-12
    rng = np.random.default_rng(0)
    moved = system.position + rng.normal(0, 2e-5, system.position.shape)
    j = nv.volume_ratio(system, tets, moved)
    assert abs(np.sum(j * tets.node_volume0) / cell - 1) < 1e-12
    assert np.std(j) > 1e-3  # bound: the nodes' own volumes did change, not an accuracy
    eps = 1e-6
    grown = dataclasses.replace(system, box=system.box * (1 + eps))
    j = nv.volume_ratio(grown, tets, system.position * (1 + eps))
    assert np.allclose(j - 1, (1 + eps) ** 3 - 1, rtol=1e-8, atol=0)


def test_forces_are_minus_the_energy_gradient_in_numpy_and_taichi(taichi):
    """numpy forces = −∂U/∂x by central differences (1e-6 of the largest), and the Taichi
    term's forces (total minus the bonds alone) = the numpy ones to 1e-10."""
    system = periodic_random()
    rng = np.random.default_rng(1)
    x = system.position + rng.normal(0.0, 1e-5, system.position.shape)
    k_term = 3e7
    tets = nv.tetrahedra(system)
    f_np = nv.forces(system, tets, k_term, x)
    scale = np.abs(f_np).max()
    h = 1e-10
    for p in rng.choice(system.n_particles, 5, replace=False):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[p, c] += h
            xm[p, c] -= h
            g = (nv.energy(system, tets, k_term, xp) - nv.energy(system, tets, k_term, xm)) / (2 * h)
            assert abs(-g - f_np[p, c]) < 1e-8 * scale     # measured 2.3e-9
    law = make_law("elastic", {"k": K_BOND})
    sims = [Simulation(system, law, 1e-7, tangential=False, terms=[NodalVolume(k_term)]),
            Simulation(system, law, 1e-7, tangential=False, accumulate="atomic")]
    for sim in sims:
        sim.x.from_numpy(x)
        sim.compute_forces()
    f_ti = sims[0].state()["force"] - sims[1].state()["force"]
    assert np.abs(f_ti - f_np).max() < 1e-10 * scale


def test_oracle_cubic_closed_form_and_random_reaches_049():
    """Static homogenisation with the term: cubic lattice C11 = 1 + r, C12 = r, C44 = α/2 to
    1e-10; a periodic random packing reaches ν = 0.49 (the bond-based term stalls near 0.45,
    results/volumetric.md) with its shear factor within 5 % of the bonds' own."""
    from tibpm.mechanics.network_solver import bulk_factors
    from tibpm.mechanics.volumetric_targets import bulk_ratio_for_poisson

    c = bulk_factors(periodic_cubic(), 0.5, True, True, bulk_ratio=2.0,
                     volumetric_weights="nodal").stiffness
    assert abs(c[0, 0] - 3.0) < 1e-10 and abs(c[0, 1] - 2.0) < 1e-10
    assert abs(c[3, 3] - 0.25) < 1e-10
    system = periodic_random()
    bonds = bulk_factors(system, 1.0, True, True)
    target = bulk_ratio_for_poisson(system, 0.49, 1.0, True, True, weights="nodal")
    assert abs(target.factors.poisson_ratio - 0.49) < 1e-8
    assert abs(target.factors.shear_factor / bonds.shear_factor - 1) < 0.05


def test_serial_and_pool_paths_agree(taichi):
    """The same 200 steps on the serial path and on the thread pool (atomic adds):
    positions to 1e-10 of the largest displacement."""
    assert_serial_and_pool_agree(periodic_random(seed=7), lambda: NodalVolume(2e7))


@pytest.mark.parametrize("factor, stable", [(0.95, True), (1.1, False)])
def test_stable_step_at_poisson_049(taichi, factor, stable):
    """ν = 0.49 on a periodic random packing (K/k from the oracle): 0.95 of the
    term's stable Δt runs 1e5 steps from random velocities with the kinetic energy bounded (below
    4 times its start); 1.1 of it stops with an InstabilityError."""
    from tibpm.mechanics.volumetric_targets import bulk_ratio_for_poisson

    system = periodic_random()
    ratio = bulk_ratio_for_poisson(system, 0.49, 1.0, True, True, weights="nodal").bulk_ratio
    term = NodalVolume(ratio * K_BOND)
    sim = Simulation(system, make_law("elastic", {"k": K_BOND}), 1e-8, alpha=1.0,
                     tangential=True, moments=True, terms=[term])
    assert_bounded_or_caught(sim, term.stable_dt(sim), factor, stable)
