"""Checks shared by the tests of force terms with a stiffness of their own (the volumetric
terms): the serial path against the thread pool, and runs at a fraction of the stable step."""

import numpy as np
import pytest

from tibpm.engine import InstabilityError, Simulation
from tibpm.laws import make_law


def assert_serial_and_pool_agree(system, make_term):
    """200 steps of ``system`` from random velocities with a 2-arm Maxwell law and the term
    ``make_term()`` on the serial path and on the thread pool (atomic adds): positions to 1e-10
    of the largest displacement (atomic sums in another order)."""
    rng = np.random.default_rng(2)
    v0 = rng.normal(0.0, 0.01, (system.n_particles, 3))
    law = make_law("maxwell", {"k": [1e6, 2e6], "mu": [1.0, 0.1], "k_e": 1e5})
    out = []
    for serial_below in (10 ** 9, 0):
        sim = Simulation(system, law, 2e-7, alpha=0.4, tangential=True, moments=True,
                         terms=[make_term()], serial_below=serial_below)
        assert sim.serial == (serial_below > 0)
        sim.v.from_numpy(v0)
        sim.step(100)
        sim.step(100)
        out.append(sim.x.to_numpy() - system.position)
    scale = np.abs(out[0]).max()
    assert scale > 0 and np.abs(out[0] - out[1]).max() < 1e-10 * scale


def assert_bounded_or_caught(sim, dt_crit, factor, stable):
    """``sim`` at ``factor`` × ``dt_crit`` from random velocities: 1e5 steps with the kinetic
    energy below 4 times its start (``stable``), else an InstabilityError."""
    sim.set_dt(factor * dt_crit)
    rng = np.random.default_rng(0)
    sim.v.from_numpy(rng.normal(0.0, 1e-3, (sim.system.n_particles, 3)))
    ke0 = sim.diagnostics()["kinetic_energy"]
    if stable:
        sim.run(100_000, every=100_000, check_every=5000)
        assert sim.diagnostics()["kinetic_energy"] < 4 * ke0
    else:
        with pytest.raises(InstabilityError):
            sim.run(100_000, every=100_000, check_every=50)
