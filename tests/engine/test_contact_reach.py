"""Contacts with a core (``reach`` < 1): a pair touches at reach × (r_i + r_j), with the Hertz
force of spheres of reach × their radii; at reach 1 nothing changes (it is the default).
Planted fault, seen to fail here: the overlap taken from the full radii."""

import dataclasses

import numpy as np
import pytest

from tibpm.engine import ContactMaterial, Contacts, Simulation
from tibpm.engine.contact_law import hertz_force, pair_constants
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R = 1.0e-3
MAT = ContactMaterial(E=1e6, nu=0.3, restitution=1.0)


@pytest.mark.parametrize("gap, reach", [(1.5, 0.8), (1.9, 1.0), (1.7, 0.8)])
def test_core_contact_force_is_hertz_of_the_shrunk_spheres(taichi, gap, reach):
    x = np.array([[0.0, 0.0, 0.0], [gap * R, 0.0, 0.0]])
    system = build_system(x, [R, R], 1000.0, 1.0, np.array([[-4 * R] * 3, [4 * R] * 3]))
    system = dataclasses.replace(system, bond_i=system.bond_i[:0], bond_j=system.bond_j[:0],
                                 rest_length=system.rest_length[:0],
                                 bond_radius=system.bond_radius[:0])
    sim = Simulation(system, make_law("elastic", {"k": 1.0}), 1e-7, tangential=False,
                     terms=[Contacts(MAT, tangential=False, exclude_bonded=False, reach=reach)])
    sim.compute_forces()
    f = sim.state()["force"]
    overlap = reach * 2 * R - gap * R
    expected = hertz_force(pair_constants(MAT, MAT, "hertz")[0], reach * R / 2, overlap)
    if overlap > 0:
        assert abs(-f[0, 0] / expected - 1) < 1e-9
    else:
        assert np.all(f == 0.0)
