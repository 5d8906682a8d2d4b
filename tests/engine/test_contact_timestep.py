"""The stable time step of contacts and local damping for settling.

A sphere on a linear-contact plane under gravity is a linear oscillator of ω = √(k_n/m) while
it stays in contact: velocity Verlet is stable below Δt = 2/ω (the Walls term's
``stable_dt``) and unstable above it. Local damping settles an elastic bounce to the static
overlap m g / k_n."""

import math

import numpy as np

from tibpm.engine import ContactMaterial, Contacts, Gravity, LocalDamping, Simulation, Wall, Walls
from tibpm.engine.contact_law import pair_constants
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R, RHO, G, K_N = 1.0e-3, 2500.0, 9.81, 1.0e3
LAW = make_law("elastic", {"k": 1.0e6})
LINEAR = ContactMaterial(restitution=1.0, friction=0.0, k_n=K_N)


def sphere_on_plane(dt_factor, lift, terms=()):
    """The sphere released at the static overlap m g / k_n minus ``lift`` (m), Δt a factor of
    the walls' stable Δt; returns (simulation, walls, static overlap)."""
    mass = RHO * 4 / 3 * math.pi * R ** 3
    static = mass * G / K_N
    system = build_system(np.array([[0.0, 0.0, R - static + lift]]), [R], RHO, 1.0,
                          np.array([[-0.05] * 3, [0.05] * 3]))
    walls = Walls([Wall("plane", material=LINEAR)], LINEAR, model="linear", tangential=False)
    probe = Simulation(system, LAW, 1e-6, terms=[walls], tangential=False)
    dt = dt_factor * walls.stable_dt(probe)
    walls = Walls([Wall("plane", material=LINEAR)], LINEAR, model="linear", tangential=False)
    sim = Simulation(system, LAW, dt, terms=[Gravity((0, 0, -G)), walls, *terms],
                     tangential=False)
    return sim, walls, static


def test_walls_stable_dt_is_two_over_omega(taichi):
    """stable_dt of an undamped linear wall contact is 2 √(m / k_n) exactly; of a Hertz pair
    2/ω with ω = √(S_n/m*)·(ζ + √(1 + ζ²)), S_n = 2E*√(R*δ) at δ = max_overlap·R."""
    sim, walls, _ = sphere_on_plane(1.0, 0.0)
    assert abs(walls.stable_dt(sim) / (2 * math.sqrt(sim.mass[0] / K_N)) - 1) < 1e-12
    mat = ContactMaterial(E=1e8, nu=0.3, restitution=0.5)
    contacts = Contacts(mat, max_overlap=0.01)
    x = np.array([[0.0, 0.0, 0.0], [3 * R, 0.0, 0.0]])
    system = build_system(x, [R, R], RHO, 1.0, np.array([[-6 * R] * 3, [6 * R] * 3]))
    pair = Simulation(system, LAW, 1e-7, terms=[contacts])
    e_star, _, beta = pair_constants(mat, mat, "hertz")[:3]
    s_t_over_s_n = 4 * pair_constants(mat, mat, "hertz")[1] / e_star  # S_t/S_n = 4 G*/E*
    stiff = 2 * e_star * math.sqrt(R / 2 * 0.01 * R) * max(1.0, s_t_over_s_n)
    zeta = math.sqrt(5 / 6) * beta
    omega = math.sqrt(stiff / (system.mass[0] / 2)) * (zeta + math.sqrt(1 + zeta ** 2))
    assert abs(contacts.stable_dt(pair) / (2 / omega) - 1) < 1e-12
    assert pair.term_stable_dt() == contacts.stable_dt(pair)


def test_just_below_the_contact_limit_is_stable_just_above_is_not(taichi):
    """Released 1 % of the static overlap above it: at 0.98 of the stable Δt the overlap stays
    within 20 % of the static one for 3000 steps; at 1.02 the oscillation grows (|λ| ≈ 1.5 a
    step) until the sphere leaves the plane within 200 steps."""
    for factor, stable in ((0.98, True), (1.02, False)):
        sim, walls, static = sphere_on_plane(factor, 0.0)
        sim.x.from_numpy(sim.x.to_numpy() + np.array([[0.0, 0.0, 0.01 * static]]))
        sim.compute_forces()  # the first half-kick with the contact force of this position
        worst = 0.0
        for _ in range(3000 if stable else 200):
            sim.step(1)
            overlap = R - sim.x.to_numpy()[0, 2]
            worst = max(worst, abs(overlap / static - 1))
        assert (worst < 0.2) == stable, (factor, worst)


def test_local_damping_settles_an_elastic_bounce(taichi):
    """Dropped from 10 static overlaps above the plane onto an elastic contact: with local
    damping α = 0.7 it rests after 3000 steps at the static overlap (to 1e-6, the plane
    carrying m g); without it, it is still bouncing (overlap off by more than 50 %)."""
    for damping in (True, False):
        terms = [LocalDamping(0.7)] if damping else []
        sim, walls, static = sphere_on_plane(0.2, 10 * static_of(), terms)
        sim.step(3000)
        overlap = R - sim.x.to_numpy()[0, 2]
        off = abs(overlap / static - 1)
        if damping:
            assert off < 1e-9, off      # measured 5.2e-13
            assert any("local non-viscous damping" in t for t in sim.describe_terms())
        else:
            assert off > 0.5, off    # bound: unstable, a lower limit, not an accuracy


def static_of():
    return RHO * 4 / 3 * math.pi * R ** 3 * G / K_N
