"""Bond renewal: bonds whose pair has moved past the stretch, compression or turn limit break
and re-form stress-free between the present neighbours, in the slots of the broken ones.

- A pair pulled apart at a constant speed v (a Maxwell bond, τ = 1 ms): the force is
  L k τ v (1 − e^(−t/τ)) (area-matched: A/L = L) until the check after the strain passes the
  limit, then the bond re-forms at the present length L′ and its force restarts from zero,
  L′ k τ v (1 − e^(−t′/τ)), to 1e-9.
- A lattice given an affine strain (no step): exactly the bonds past a limit break, the
  neighbours within λ (r_i + r_j) get new bonds of their present length, and those carry zero
  force (to 1e-12 of a unit strain's) while the bonds kept carry y ε L; a rigid turn past the
  turn limit renews every bond on the same pairs along the new axes, one below it none.

Planted faults, each seen to fail here: renewal off (no check ever runs), new bonds keeping the
old slot's history, new bonds formed 2 % short of the present length."""

import math

import numpy as np
import pytest

from tibpm.engine import Motion, Simulation
from tibpm.engine.terms.renewal import BondRenewal, with_spare_bonds
from tibpm.laws import make_law
from tibpm.sample.packing import cubic_lattice
from tibpm.sample.system import build_system

R, RHO, K = 1.0e-3, 2500.0, 1.0e6
SPEED, DT = 0.01, 1e-6      # m/s, s: the extension grows 1e-8 m a step, the strain 5e-6
LIMIT, EVERY = 0.0101, 100  # passed after step 2020, seen at the check of step 2100
TAU = 1e-3                  # s, the bond's Maxwell time


def test_pulled_pair_renews_at_the_check_and_restarts_from_zero(taichi):
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    system = build_system(x, [R, R], RHO, 1.05, np.array([[-8 * R] * 3, [8 * R] * 3]),
                          group=np.array([1, 2]))
    renewal = BondRenewal(stretch=LIMIT, every=EVERY)
    # a Maxwell arm of τ = 1 ms (exponential update: exact for this linear strain history)
    law = make_law("maxwell", {"k": [K], "mu": [K * TAU], "k_e": 0.0}, "exponential")
    sim = Simulation(system, law, DT, tangential=False,
                     motions={1: Motion(), 2: Motion(velocity=(SPEED, 0.0, 0.0))},
                     terms=[renewal])
    L = system.rest_length[0]
    sim.step(2100)                      # the check at 2100 has not run yet
    ext = 2100 * SPEED * DT

    def maxwell(t):                     # the arm's stress (Pa·m) after t at extension rate v
        return K * TAU * SPEED * (1.0 - math.exp(-t / TAU))

    assert abs(sim.group_forces()[2][0] / (-L * maxwell(2100 * DT)) - 1) < 1e-9
    assert renewal.broken == 0
    sim.step(EVERY)                     # renewed at 2100, then 100 steps
    assert (renewal.broken, renewal.formed) == (1, 1)
    new_length = L + ext
    assert abs(sim.bond_geom.to_numpy()[0, 0] / new_length - 1) < 1e-12
    assert abs(sim.group_forces()[2][0] / (-new_length * maxwell(EVERY * DT)) - 1) < 1e-9


def lattice(term, tangential=True):
    x, r, box = cubic_lattice([3, 3, 3], R)
    system = build_system(x, r, RHO, 1.05, box)
    sim = Simulation(system, make_law("elastic", {"k": K}), DT, tangential=tangential,
                     terms=[term])
    return sim, system


def strained(system, F):
    c = system.position.mean(axis=0)
    return c + (system.position - c) @ np.asarray(F).T


def bond_lengths(sim, nb):
    x = sim.x.to_numpy()
    ij = sim.bond_ij.to_numpy()[:nb]
    return np.linalg.norm(x[ij[:, 1]] - x[ij[:, 0]], axis=1), ij


def test_affine_strain_replaces_the_bonds_past_the_limit_by_stress_free_ones(taichi):
    term = BondRenewal(stretch=0.05, compression=0.05, every=10 ** 9)
    sim, system = lattice(term)
    nb = system.n_bonds
    d0 = system.position[system.bond_j] - system.position[system.bond_i]
    along_z = np.abs(d0[:, 2]) > 0.5 * R
    sim.x.from_numpy(strained(system, np.diag([1.03, 1.03, 0.8])))
    term.renew(sim)
    # the z bonds (strain −0.2) broke and re-formed on the same pairs (1.6 R < 2.1 R); the
    # lateral ones (strain 0.03) were kept, and no other pair is that close
    assert (term.broken, term.formed) == (int(along_z.sum()), int(along_z.sum()))
    assert np.all(term.intact.to_numpy()[:nb] == 1)
    length, ij = bond_lengths(sim, nb)
    geom = sim.bond_geom.to_numpy()[:nb]
    pairs = {tuple(sorted(p)) for p in ij.tolist()}
    assert pairs == {tuple(sorted(p)) for p in zip(system.bond_i.tolist(), system.bond_j.tolist())}
    renewed = np.abs(sim.x.to_numpy()[ij[:, 1], 2] - sim.x.to_numpy()[ij[:, 0], 2]) > 0.5 * R
    np.testing.assert_allclose(geom[renewed, 0], 1.6 * R, rtol=1e-12)
    sim.compute_forces()
    force = sim.bond_forces()["force"][:nb]
    unit = K * 2 * R * R       # the force of a unit strain on a bond of the lattice (k L)
    assert np.abs(force[renewed]).max() < 1e-12 * unit
    kept = ~renewed
    np.testing.assert_allclose(np.linalg.norm(force[kept], axis=1),
                               K * geom[kept, 0] * 0.03 * 2 * R, rtol=1e-9)
    s = term.structure(sim)
    assert s["coordination"] == pytest.approx(2 * nb / system.n_particles)


def test_new_bonds_fill_spare_slots_and_count_those_left_out(taichi):
    x, r, box = cubic_lattice([3, 3, 3], R)
    system = build_system(x, r, RHO, 1.05, box)
    nb = system.n_bonds
    # new bonds to the face diagonals (2.83 R < 1.5 × 2R): 72 pairs, room for 10 of them
    term = BondRenewal(stretch=0.05, every=10 ** 9, bond_lambda=1.5, active=nb)
    sim = Simulation(with_spare_bonds(system, 10), make_law("elastic", {"k": K}), DT,
                     terms=[term])
    sim.compute_forces()
    assert np.abs(sim.bond_forces()["force"][nb:]).max() == 0.0   # spare slots: no force
    term.renew(sim)
    assert (term.broken, term.formed, term.short) == (0, 10, 72 - 10)
    assert np.all(term.intact.to_numpy()[:nb + 10] == 1)
    length, _ = bond_lengths(sim, nb + 10)
    np.testing.assert_allclose(length[nb:], 2 * math.sqrt(2) * R, rtol=1e-12)


@pytest.mark.parametrize("angle, renewed", [(0.15, True), (0.1, False)])
def test_a_rigid_turn_past_the_limit_renews_every_bond(taichi, angle, renewed):
    term = BondRenewal(stretch=0.05, turn=0.1, every=10 ** 9)
    sim, system = lattice(term)
    nb = system.n_bonds
    # about the body diagonal u: every lattice bond turns by 2 asin(sin(θ/2) |n × u|) ≈ 0.82 θ
    u = np.ones(3) / math.sqrt(3.0)
    cross = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    turn = (math.cos(angle) * np.eye(3) + math.sin(angle) * cross
            + (1 - math.cos(angle)) * np.outer(u, u))
    sim.x.from_numpy(strained(system, turn))
    term.renew(sim)
    assert (term.broken, term.formed) == ((nb, nb) if renewed else (0, 0))
    axis = term.ref_axis.to_numpy()[:nb]
    length, ij = bond_lengths(sim, nb)
    d = sim.x.to_numpy()[ij[:, 1]] - sim.x.to_numpy()[ij[:, 0]]
    cos = np.einsum("bc,bc->b", d / length[:, None], axis)
    assert np.all(cos > (1 - 1e-12 if renewed else math.cos(0.1)))


def test_bad_values_are_named():
    for kwargs, word in (({"stretch": -0.1}, "stretch"), ({"stretch": 0.1, "turn": 4.0}, "turn"),
                         ({"stretch": 0.1, "every": 0}, "every"),
                         ({"stretch": 0.1, "bond_lambda": 0.9}, "bond_lambda")):
        with pytest.raises(ValueError, match=word):
            BondRenewal(**kwargs)


@pytest.mark.parametrize("beyond", [True, False])
def test_bonds_beyond_the_bonding_distance_break_when_asked(taichi, beyond):
    """Lateral strain 0.06: the lateral pairs at 2.12 R are past λ (r_i + r_j) = 2.1 R, within
    the stretch limit 0.1: they break (and stay unbonded) only with break_beyond_reach."""
    term = BondRenewal(stretch=0.1, every=10 ** 9, break_beyond_reach=beyond)
    sim, system = lattice(term)
    d0 = system.position[system.bond_j] - system.position[system.bond_i]
    lateral = int((np.abs(d0[:, 2]) < 0.5 * R).sum())
    sim.x.from_numpy(strained(system, np.diag([1.06, 1.06, 1.0])))
    term.renew(sim)
    assert (term.broken, term.formed) == ((lateral, 0) if beyond else (0, 0))
    assert term.structure(sim)["bonds"] == system.n_bonds - (lateral if beyond else 0)
