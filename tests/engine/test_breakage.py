"""Bond breakage: a bond pulled apart at a constant speed breaks at the step the
criterion predicts (normal strain, and normal stress σ = F_n/A = k ε for an elastic bond),
exerts nothing afterwards, and its pair then feels only the contact law."""

import math

import numpy as np
import pytest

from tibpm.engine import BondBreakage, ContactMaterial, Contacts, Motion, Simulation
from tibpm.engine.contact_law import hertz_force, pair_constants
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R, RHO, K = 1.0e-3, 2500.0, 1.0e6
SPEED, DT = 0.01, 1e-6      # m/s, s: the extension grows 1e-8 m a step
LIMIT = 0.01 + 2.5e-6       # strain (5e-6 a step): between the 2000th and the 2001st step's


def pulled_pair(breakage, contacts=False):
    """Particle 0 fixed (group 1), particle 1 (group 2) pulled along x at SPEED."""
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    system = build_system(x, [R, R], RHO, 1.01, np.array([[-8 * R] * 3, [8 * R] * 3]),
                          group=np.array([1, 2]))
    assert system.n_bonds == 1
    terms = [breakage]
    mat = ContactMaterial(E=1e8, nu=0.3, restitution=1.0)
    if contacts:
        terms.append(Contacts(mat, tangential=False))
    sim = Simulation(system, make_law("elastic", {"k": K}), DT, tangential=False,
                     motions={1: Motion(), 2: Motion(velocity=(SPEED, 0.0, 0.0))}, terms=terms)
    return sim, system, mat


@pytest.mark.parametrize("criterion", ["strain", "tensile"])
def test_bond_breaks_at_the_predicted_step(taichi, criterion):
    """Strain ε_n = n v Δt / L after n steps; limit ε_c (or σ_c = k ε_c) between steps 2000 and
    2001: intact with the elastic force y·ext (y = kA/L, to 1e-9) after 2000 steps; broken at
    the 2001st (time 2001 Δt recorded, at the midpoint), no force after it."""
    breakage = (BondBreakage(strain=LIMIT) if criterion == "strain"
                else BondBreakage(tensile=K * LIMIT))
    sim, system, _ = pulled_pair(breakage)
    L = system.rest_length[0]
    limit_steps = LIMIT * L / (SPEED * DT)
    n_break = math.floor(limit_steps) + 1
    sim.step(n_break - 1)
    y = K * math.pi * system.bond_radius[0] ** 2 / L
    ext = SPEED * DT * (n_break - 1)
    assert abs(sim.group_forces()[2][0] / (-y * ext) - 1) < 1e-9
    assert breakage.record(sim)["broken_bonds"][0] == 0
    sim.step(1)
    rec = breakage.record(sim)
    assert rec["broken_bonds"][0] == 1
    assert abs(rec["bond_broken_time"][0][0] / (n_break * DT) - 1) < 1e-12
    midpoint = 0.5 * (2 * R + SPEED * DT * n_break)
    assert abs(rec["bond_broken_at"][0][0, 0] - midpoint) < 1e-12
    assert np.all(sim.group_forces() == 0.0)
    sim.step(10)
    assert np.all(sim.group_forces() == 0.0)


def test_a_broken_pair_feels_only_the_contact_law(taichi):
    """After the bond broke, particle 1 is driven back into particle 0: the force between them
    is the Hertz force of their overlap (to 1e-9), no bond force (the pair was handed to the
    contact search)."""
    breakage = BondBreakage(strain=LIMIT)
    sim, system, mat = pulled_pair(breakage, contacts=True)
    sim.step(2100)
    assert breakage.record(sim)["broken_bonds"][0] == 1
    back = 2100 * SPEED * DT + 0.002 * R  # back past contact by 0.2 % of R
    sim.set_motion(2, Motion(velocity=(-SPEED, 0.0, 0.0)))
    sim.step(int(round(back / (SPEED * DT))))
    x = sim.x.to_numpy()
    overlap = 2 * R - (x[1, 0] - x[0, 0])
    assert overlap > 0
    hertz = hertz_force(pair_constants(mat, mat, "hertz")[0], R / 2, overlap)
    assert abs(sim.group_forces()[2][0] / hertz - 1) < 1e-9


def test_a_broken_bond_reads_zero_and_may_reach_zero_length(taichi):
    """Intact, the read-out gives the elastic force y·ext in tension (to 1e-9); once broken it
    reads exactly zero force and torque, and the pair may then pass through one another: with
    the two centres at one point the zero-length check (which guards intact bonds only) finds
    nothing and a stability check passes."""
    from tibpm.engine.diagnostics import check_stability

    sim, system, _ = pulled_pair(BondBreakage(strain=LIMIT))
    L = system.rest_length[0]
    y = K * math.pi * system.bond_radius[0] ** 2 / L
    sim.step(1000)
    assert abs(sim.bond_normal_force()[0] / (y * SPEED * DT * 1000) - 1) < 1e-9
    sim.step(1100)
    out = sim.bond_forces()
    assert out["normal"][0] == 0.0
    for key in ("force", "torque_i", "torque_j"):
        assert np.all(out[key] == 0.0), key
    x = sim.x.to_numpy()
    x[1] = x[0]
    sim.x.from_numpy(x)
    assert sim.diag.first_zero_length_bond() is None
    check_stability(sim, sim.diag, None, DT, 1e8)
