"""The flowing nodal-volume term: a rebuild of the tetrahedra carries each particle's dilatation.

A free cubic box compressed affinely by 10 % along z, held still: the term's first rebuild
tiles it anew, and every node volume ratio is still 0.9, the reference volume unchanged.
Planted fault, seen to fail: the rebuild without the carry (v0' = v', so J = 1)."""

import dataclasses

import numpy as np
import pytest

from tibpm.engine import Simulation
from tibpm.engine.terms import FlowingNodalVolume
from tibpm.laws import make_law
from tibpm.sample.packing import cubic_lattice
from tibpm.sample.system import build_system


def test_rebuild_keeps_the_affine_dilatation(taichi):
    x, r, box = cubic_lattice([4, 4, 4], 0.5e-3)
    system = build_system(x, r, 1000.0, 1.05, box, (False, False, False))
    term = FlowingNodalVolume(1.0e4, every=2)
    sim = Simulation(system, make_law("elastic", {"k": 1.0e4}), 1e-9, terms=[term])
    squeezed = system.position * np.array([1.0, 1.0, 0.9])
    sim.x.from_numpy(squeezed)
    sim.step(2)
    assert term.rebuilds == 0
    sim.step(1)
    assert term.rebuilds == 1
    j = term.record(sim)["volume_ratio"][0]
    np.testing.assert_allclose(j, 0.9, rtol=1e-9)       # measured 1.8e-10
    assert term.tets.node_volume0.sum() == pytest.approx(
        np.prod(system.position.max(0) - system.position.min(0)), rel=1e-9, abs=0)
