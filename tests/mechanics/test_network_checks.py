"""The network checks against what is known of a bonded network: the lowest eigenfrequency of
the cubic slab against a dense eigensolve of the condensed stiffness, the largest of one bond
against √(kA/(Lm)), and the rattlers and loose clusters of hand-cut networks."""

import dataclasses

import numpy as np
import scipy.linalg as sla

from factories import cubic_slab
from tibpm.mechanics.network_checks import check_network, eigenfrequency_range
from tibpm.mechanics.network_solver import bond_operators


def dense_lowest(system, held):
    """ω_min (rad/s, 1 Pa) of M⁻¹K_c: the rotations condensed out by a pseudo-inverse."""
    n = system.n_particles
    free = np.arange(6 * n).reshape(n, 6)[~held].ravel()
    k = bond_operators(system).stiffness.toarray()[np.ix_(free, free)]
    t = (free % 6) < 3
    kc = k[np.ix_(t, t)] - k[np.ix_(t, ~t)] @ np.linalg.pinv(
        k[np.ix_(~t, ~t)], rcond=1e-10) @ k[np.ix_(~t, t)]
    lam = sla.eigh(kc, np.diag(np.repeat(system.mass[~held], 3)), eigvals_only=True)
    return float(np.sqrt(lam[0]))


def cut_bonds(system, keep_bond):
    return dataclasses.replace(system, bond_i=system.bond_i[keep_bond],
                               bond_j=system.bond_j[keep_bond],
                               rest_length=system.rest_length[keep_bond],
                               bond_radius=system.bond_radius[keep_bond])


def test_lowest_eigenfrequency_of_the_slab_is_the_dense_one():
    """Sparse shift-invert on the translations = the dense condensed eigensolve to 1e-6 (the
    lattice's free gear spins left out). Planted fault: scaling the reduced operator by
    1/√m instead of √m gave ω_min = 0 and failed here."""
    system, _, _ = cubic_slab(6)
    held = system.group > 0
    lowest, highest = eigenfrequency_range(system, held)
    assert abs(lowest / dense_lowest(system, held) - 1) < 1e-9    # measured 1.7e-13
    found = check_network(system, (1, 2))
    assert not found.floppy and found.problems() == [] and found.doubts() == []
    assert found.coordination == 6.0 and found.isostatic == 4.0


def test_one_bond_highest_frequency_and_floppy():
    """A particle bonded to one held particle: ω_max = √(kA/(L m)) (k = 1 Pa) along the bond;
    sideways it pivots (its rotation relaxed), a zero mode, and it is a rattler."""
    from factories import two_bonded_particles

    system = two_bonded_particles()
    system = dataclasses.replace(system, group=np.array([1, 0], np.int32))
    lowest, highest = eigenfrequency_range(system, system.group == 1)
    area, length = np.pi * system.bond_radius[0] ** 2, system.rest_length[0]
    assert abs(highest / np.sqrt(area / length / system.mass[1]) - 1) < 1e-9
    # bound: a zero mode, its frequency √(round-off) of ω_max (measured 1e-6 of it)
    assert lowest < 1e-5 * highest
    found = check_network(system, (1,))
    assert found.rattlers == 1


def test_rattler_and_loose_cluster_and_cut_slab():
    """A free particle left with 2 bonds is a rattler (pruned, so the network stays rigid but
    is doubted); a 2×2×2 block cut from the rest is a loose cluster; a slab cut through its
    middle joins no plates and is floppy."""
    system, h, _ = cubic_slab(6, lateral=(4, 4))
    x = system.position
    lone = int(np.flatnonzero((system.group == 0))[0])
    touching = np.flatnonzero((system.bond_i == lone) | (system.bond_j == lone))
    keep = np.ones(system.n_bonds, bool)
    keep[touching[2:]] = False
    found = check_network(cut_bonds(system, keep), (1, 2))
    assert found.rattlers == 1 and not found.floppy and "rattlers" in found.doubts()[0]

    step = 2 * system.radius[0]
    cell = np.round((x - x.min(axis=0)) / step).astype(int)
    block = (cell[:, 0] < 2) & (cell[:, 1] < 2) & (cell[:, 2] >= 2) & (cell[:, 2] < 4)
    across = block[system.bond_i] != block[system.bond_j]
    found = check_network(cut_bonds(system, ~across), (1, 2))
    assert found.loose_clusters == 1 and found.loose_particles == 8 and not found.floppy

    middle = (cell[system.bond_i, 2] <= 2) != (cell[system.bond_j, 2] <= 2)
    found = check_network(cut_bonds(system, ~middle), (1, 2))
    assert found.joins_groups is False and found.floppy
    assert "no bonded path" in " ".join(found.problems())


def test_free_body_is_judged_by_coordination_and_loose_clusters():
    """An open cubic slab, nothing prescribed: coordination 2·bonds/particles over all its
    particles, no eigenfrequencies, not floppy; cut in two halves it is (a cluster joined to
    nothing). Planted fault: free_body ignored gave the eigenfrequency verdict instead."""
    system, _, _ = cubic_slab(6)
    found = check_network(system, (), free_body=True)
    assert found.coordination == 2 * system.n_bonds / system.n_particles
    assert np.isnan(found.lowest) and not found.floppy
    z = system.position[:, 2]
    mid = 0.5 * (z.min() + z.max())
    halves = cut_bonds(system, (z[system.bond_i] < mid) == (z[system.bond_j] < mid))
    cut = check_network(halves, (), free_body=True)
    assert cut.loose_clusters == 1 and cut.floppy
