"""Contacts, walls, breakage and local damping through every step path the builder may pick
for them: a pair-loop term takes atomic adds, serially on one thread for small
samples or on the thread pool (a launch per step) otherwise; GPUs take the pool's kernels.
Both CPU paths must give the same state to rounding on one sample where every term acts:
a random bonded packing squeezed by 2 % (bonds in compression, the unbonded pairs in Hertz
contact), every second bond removed, a periodic axis, a floor and a cylinder wall, gravity,
random velocities and spins, bonds breaking by shear stress during the run, rolling resistance
on the particle and wall contacts, and the finite walls: a disc, a rectangle and a mesh of
two triangles."""

import dataclasses

import numpy as np
import pytest

from tibpm.engine import (BondBreakage, ContactMaterial, Contacts, Gravity, LocalDamping,
                          RollingResistance, Simulation, Wall, Walls)
from tibpm.laws import make_law
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

STEPS = 60
RTOL_DISPLACEMENT = 1e-9  # of the largest displacement: contact sums in another order


@pytest.fixture(scope="module")
def sample():
    size = np.array([0.0061, 0.004, 0.004])
    x, r, _ = random_packing(size, 0.45, 0.3e-3, 0.05e-3, seed=11, periodic=(True, False, False))
    box = np.array([[0.0, 0.0, 0.0], size])
    centre = size / 2
    x = centre + 0.98 * (x - centre)
    system = build_system(x, r, 1000.0, 1.1, box, periodic=(True, False, False))
    keep = np.arange(system.n_bonds) % 2 == 0
    system = dataclasses.replace(system, bond_i=system.bond_i[keep], bond_j=system.bond_j[keep],
                                 rest_length=system.rest_length[keep] / 0.98,
                                 bond_radius=system.bond_radius[keep])
    rng = np.random.default_rng(5)
    v0 = rng.normal(0.0, 0.05, (system.n_particles, 3))
    w0 = rng.normal(0.0, 50.0, (system.n_particles, 3))
    return system, v0, w0


def run(system, v0, w0, **kw):
    mat = ContactMaterial(E=1e6, nu=0.3, restitution=0.5, friction=0.4)
    steel = ContactMaterial(E=1e8, nu=0.3, restitution=0.7, friction=0.2)
    top = 3.9e-3  # the finite walls touch the top layer
    square = np.array([[[0, 0, top], [6e-3, 0, top], [6e-3, 2e-3, top]],
                       [[0, 0, top], [6e-3, 2e-3, top], [0, 2e-3, top]]])
    rolling = RollingResistance(friction=0.1)
    walls = Walls([Wall("plane", point=(0, 0, 0.3e-3), material=steel),
                   Wall("cylinder_outside", point=(0, 2e-3, 2e-3), normal=(1, 0, 0),
                        radius=0.5e-3, material=steel),
                   Wall("disc", point=(1.5e-3, 3e-3, top), radius=1e-3, material=steel),
                   Wall("rectangle", point=(4.5e-3, 3e-3, top), size=(2e-3, 1.5e-3),
                        material=steel),
                   Wall("mesh", triangles=square, material=steel)], mat, rolling=rolling)
    breakage = BondBreakage(shear=2.0e3)
    terms = [Gravity((0, 0, -9.81)), Contacts(mat, rolling=rolling), walls, breakage,
             LocalDamping(0.1)]
    sim = Simulation(system, make_law("elastic", {"k": 1.0e6}), 2e-7, alpha=0.4,
                     moments=True, terms=terms, **kw)
    sim.v.from_numpy(v0)
    sim.w.from_numpy(w0)
    sim.step(STEPS // 2)
    sim.step(STEPS - STEPS // 2)
    return sim, {"x": sim.x.to_numpy() - system.position, "v": sim.v.to_numpy(),
                 "w": sim.w.to_numpy(), "wall": walls.record(sim)["wall_force"][0],
                 "broken": breakage.record(sim)["broken_bonds"][0]}


def test_serial_and_pool_paths_agree(taichi, sample):
    system, v0, w0 = sample
    serial_sim, serial = run(system, v0, w0)
    pool_sim, pool = run(system, v0, w0, serial_below=0)
    assert serial_sim.serial and not pool_sim.serial
    assert serial_sim.accumulate == pool_sim.accumulate == "atomic"
    assert serial["broken"] > 0 and serial["broken"] == pool["broken"]
    assert np.all(np.abs(serial["wall"]).max(axis=1) > 0)  # every wall touches
    scale = np.abs(serial["x"]).max()
    assert np.abs(pool["x"] - serial["x"]).max() < RTOL_DISPLACEMENT * scale
    for key in ("v", "w", "wall"):
        big = np.abs(serial[key]).max()
        assert np.abs(pool[key] - serial[key]).max() < 1e-9 * big, key
