"""Particle–particle contact against analytic answers: Hertz impact duration and
restitution, linear spring–dashpot restitution and duration, Coulomb sliding with the
tangential history kept across steps and neighbour-list rebuilds, and the Verlet skin."""

import dataclasses
import math

import numpy as np
import pytest

from tibpm.engine import ContactMaterial, Contacts, Motion, Simulation
from tibpm.engine.contact_law import (damping_beta, hertz_contact_time, hertz_force,
                                      pair_constants)
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R = 1.0e-3      # m
RHO = 2500.0    # kg/m³
LAW = make_law("elastic", {"k": 1.0e6})


def unbonded(system):
    """The system without its bonds (touching spheres, no bond between them)."""
    empty = np.zeros(0, int)
    return dataclasses.replace(system, bond_i=empty, bond_j=empty, rest_length=np.zeros(0),
                               bond_radius=np.zeros(0))


def two_spheres(gap=0.1 * R, group=None):
    x = np.array([[0.0, 0.0, 0.0], [2 * R + gap, 0.0, 0.0]])
    return unbonded(build_system(x, [R, R], RHO, 1.0, np.array([[-6 * R] * 3, [6 * R] * 3]),
                                 group=group))


def impact(term, speed, dt, max_steps=20000):
    """Two free spheres approaching head-on at relative speed ``speed`` (m/s): (contact
    duration s, restitution)."""
    system = two_spheres()
    sim = Simulation(system, LAW, dt, terms=[term])
    sim.v.from_numpy(np.array([[speed / 2, 0, 0], [-speed / 2, 0, 0]]))
    touching, steps = 0, 0
    while steps < max_steps:
        sim.step(1)
        steps += 1
        x = sim.x.to_numpy()
        if x[1, 0] - x[0, 0] < 2 * R:
            touching += 1
        elif touching:
            break
    v = sim.v.to_numpy()
    return touching * dt, (v[1, 0] - v[0, 0]) / speed


def test_hertz_impact_duration_and_restitution(taichi):
    """Elastic: contact time within 1 % of 2.87 (m*²/(R* E*² v))^{1/5} (the constant 2.87 is
    itself rounded: 2.868) and e = 1 to 1e-6; damped with e = 0.5: the rebound speed ratio within
    1 % of 0.5 (the 2√(5/6)β damping of LIGGGHTS / LAMMPS)."""
    speed, dt = 0.5, 2e-7
    m_star = RHO * 4 / 3 * math.pi * R ** 3 / 2
    for e in (1.0, 0.5):
        mat = ContactMaterial(E=1e8, nu=0.3, restitution=e, friction=0.5)
        t_c, e_sim = impact(Contacts(mat), speed, dt)
        if e == 1.0:
            want = hertz_contact_time(pair_constants(mat, mat, "hertz")[0], R / 2, m_star, speed)
            assert abs(t_c / want - 1) < 3e-3, (t_c, want)     # measured 9.8e-4
            assert abs(e_sim - 1) < 2e-7, e_sim                 # measured 4.7e-8
        else:
            assert abs(e_sim / e - 1) < 5e-4, e_sim              # measured 1.7e-4


def test_linear_spring_dashpot_restitution_and_duration(taichi):
    """Linear model, k_n = 1e4 N/m, e = 0.7: rebound ratio within 0.5 % of
    exp(−πζ/√(1 − ζ²)) with ζ = c/(2√(k m*)) from the set e, and the contact time within
    0.5 % of π/√(k/m* (1 − ζ²)) (Δt = 1/300 of it)."""
    k_n, e = 1.0e4, 0.7
    mat = ContactMaterial(E=1e8, restitution=e, k_n=k_n, k_t=0.0, friction=0.0)
    m_star = RHO * 4 / 3 * math.pi * R ** 3 / 2
    zeta = damping_beta(e)
    t_c = math.pi / math.sqrt(k_n / m_star * (1 - zeta ** 2))
    got_t, got_e = impact(Contacts(mat, model="linear", tangential=False), 0.5, t_c / 300)
    assert abs(got_e / math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)) - 1) < 5e-3, got_e
    # bound: one step of t_c/300 (3.3e-3): the duration is counted in steps (measured 0)
    assert abs(got_t / t_c - 1) < 5e-3, (got_t, t_c)


def orbit(sim_steps, omega, delta, mu, rebuild_at=None):
    """Sphere 2 (prescribed) orbits sphere 1 (fixed) about z through 1's centre at distance
    2R − δ, spinning with the orbit: its contact point slides at a_1 Ω over sphere 1, the
    overlap fixed. Returns per step (normal force N, tangential force N) on sphere 2."""
    system = two_spheres(gap=-delta, group=np.array([1, 2]))
    mat = ContactMaterial(E=1e8, nu=0.3, restitution=1.0, friction=mu)
    term = Contacts(mat)
    sim = Simulation(system, LAW, 1e-6, terms=[term],
                     motions={1: Motion(), 2: Motion(spin=(0.0, 0.0, omega), center=(0, 0, 0))})
    out = []
    for k in range(sim_steps):
        if rebuild_at is not None and k == rebuild_at:
            term.neighbours.rebuild()
        sim.step(1)
        x = sim.x.to_numpy()
        n = (x[1] - x[0]) / np.linalg.norm(x[1] - x[0])
        force = sim.group_forces()[2]
        out.append((force @ n, np.linalg.norm(force - (force @ n) * n)))
    return np.array(out), mat


def test_coulomb_cap_and_history_kept_across_steps_and_rebuilds(taichi):
    """Fixed overlap δ = 1e-5 m, sliding speed a Ω: the normal force is the Hertz force
    (4/3)E*√R* δ^{3/2} to 1e-9; the tangential force grows as S_t ξ = 8G*√(R*δ)·a·Ω·t (the
    history kept from step to step, also across a neighbour-list rebuild at step 30) to 1e-3,
    until it reaches μF_n, where it stays (Coulomb cap) to 1e-9."""
    delta, omega, mu = 1e-5, 10.0, 0.3
    steps = 400
    forces, mat = orbit(steps, omega, delta, mu, rebuild_at=30)
    e_star, g_star = pair_constants(mat, mat, "hertz")[:2]
    f_n = hertz_force(e_star, R / 2, delta)
    assert np.abs(forces[:, 0] / f_n - 1).max() < 1e-9
    slide = (R - delta / 2) * omega * 1e-6 * np.arange(1, steps + 1)
    elastic = 8 * g_star * math.sqrt(R / 2 * delta) * slide
    capped = mu * f_n
    want = np.minimum(elastic, capped)
    below = elastic < 0.95 * capped
    assert below.sum() > 50 and (~below).sum() > 50
    assert np.abs(forces[below, 1] / want[below] - 1).max() < 1e-9     # measured 3.3e-11
    assert np.abs(forces[elastic > 1.05 * capped, 1] / capped - 1).max() < 1e-9


def test_the_skin_rebuild_catches_an_approaching_pair(taichi):
    """Two spheres start 10 skins apart and approach at 1 m/s: the list is rebuilt as they
    close (at least one rebuild after the first build), so they collide and rebound (relative speed reversed,
    elastic: to 1e-6). With the rebuild skipped they would pass through each other."""
    mat = ContactMaterial(E=1e8, nu=0.3, restitution=1.0, friction=0.0)
    term = Contacts(mat, tangential=False, skin=0.05 * R)
    system = two_spheres(gap=0.5 * R)
    sim = Simulation(system, LAW, 2e-7, terms=[term], tangential=False)
    sim.v.from_numpy(np.array([[0.5, 0, 0], [-0.5, 0, 0]]))
    sim.step(6000)
    v = sim.v.to_numpy()
    assert term.neighbours.rebuilds >= 1    # bound: a count, not an accuracy
    assert abs((v[1, 0] - v[0, 0]) - 1.0) < 1e-6, v
    record = term.record(sim)
    assert record["neighbour_rebuilds"][0] == term.neighbours.rebuilds


def test_bonded_pairs_feel_no_contact_unless_asked(taichi):
    """A bonded pair pushed together 1 % of R: the bond force alone with exclude_bonded (the
    default), bond plus Hertz force with exclude_bonded=False (difference = the Hertz force
    to 1e-9)."""
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    system = build_system(x, [R, R], RHO, 1.01, np.array([[-6 * R] * 3, [6 * R] * 3]))
    assert system.n_bonds == 1
    mat = ContactMaterial(E=1e8, nu=0.3, restitution=1.0)
    pushed = x.copy()
    pushed[1, 0] -= 0.01 * R
    out = []
    for exclude in (True, False):
        sim = Simulation(system, LAW, 1e-7, tangential=False,
                         terms=[Contacts(mat, tangential=False, exclude_bonded=exclude)])
        sim.x.from_numpy(pushed)
        sim.compute_forces()
        out.append(sim.state()["force"][1, 0])
    hertz = hertz_force(pair_constants(mat, mat, "hertz")[0], R / 2, 0.01 * R)
    assert abs((out[1] - out[0]) / hertz - 1) < 1e-9, (out, hertz)
