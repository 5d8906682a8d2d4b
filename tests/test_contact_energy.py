"""A frictionless elastic box of spheres conserves energy (issue 14): 64 spheres with random
velocities in a box of six Hertz walls, Hertz contacts without friction or damping; kinetic
plus Hertz elastic energy (8/15) E* √R* δ^{5/2} per contact stays within 1e-4 of its start
over 30,000 steps, with Δt = 0.03 of the stable step at 1 % overlap (the error is Verlet's,
second order: 2.6e-4 at 0.05 and 1.2e-3 at 0.1 with speeds three times larger), the
collisions and more than ten neighbour-list rebuilds on the way."""

import math

import numpy as np

from tibpm.engine import ContactMaterial, Contacts, Simulation, Wall, Walls
from tibpm.engine.contact_law import pair_constants
from tibpm.laws import make_law
from tibpm.system import build_system

R, RHO, SIDE = 0.5e-3, 2500.0, 8e-3


def hertz_energy(e_star, r_star, delta):
    return 8.0 / 15.0 * e_star * np.sqrt(r_star) * delta ** 2.5


def total_energy(sim, e_star_pp, e_star_pw):
    x, v = sim.x.to_numpy(), sim.v.to_numpy()
    energy = 0.5 * np.sum(sim.mass * np.sum(v * v, axis=1))
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    i, j = np.triu_indices(len(x), 1)
    overlap = np.maximum(2 * R - d[i, j], 0.0)
    energy += hertz_energy(e_star_pp, R / 2, overlap).sum()
    for axis in range(3):
        for wall_at in (0.0, SIDE):
            overlap = np.maximum(R - np.abs(x[:, axis] - wall_at), 0.0)
            energy += hertz_energy(e_star_pw, R, overlap).sum()
    return energy


def test_elastic_box_conserves_energy(taichi):
    grid = (np.arange(4) + 0.5) * SIDE / 4
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    system = build_system(x, np.full(len(x), R), RHO, 1.0, np.array([[0.0] * 3, [SIDE] * 3]))
    assert system.n_bonds == 0
    mat = ContactMaterial(E=1e7, nu=0.3, restitution=1.0, friction=0.0)
    walls = [Wall("plane", point=p, normal=n, material=mat)
             for axis in range(3)
             for p, n in (((0.0,) * 3, tuple(float(a == axis) for a in range(3))),
                          (tuple(SIDE * float(a == axis) for a in range(3)),
                           tuple(-float(a == axis) for a in range(3))))]
    contacts = Contacts(mat, tangential=False, skin=0.5 * R)
    wall_term = Walls(walls, mat, tangential=False)
    probe = Simulation(system, make_law("elastic", {"k": 1e6}), 1e-7, tangential=False,
                       terms=[Contacts(mat, tangential=False)])
    dt = 0.03 * Contacts(mat, tangential=False, max_overlap=0.01).stable_dt(probe)
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), dt, tangential=False,
                     terms=[contacts, wall_term])
    rng = np.random.default_rng(3)
    sim.v.from_numpy(rng.normal(0.0, 0.1, (len(x), 3)))
    e_pp = pair_constants(mat, mat, "hertz")[0]
    start = total_energy(sim, e_pp, e_pp)
    worst = 0.0
    for _ in range(20):
        sim.step(1500)
        worst = max(worst, abs(total_energy(sim, e_pp, e_pp) / start - 1))
    assert worst < 1e-4, worst
    assert contacts.neighbours.rebuilds > 10
