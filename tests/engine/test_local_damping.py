"""Local non-viscous damping against its closed form: a free sphere falling under gravity
with damping α feels m g − α |m g| sign(v) = (1 − α) m g once it moves, so from rest its
velocity is v = (1 − α) g t (the first half-kick opens from v = 0, where sign(0) = 0 gives
the full g for half a step: v_n = (1 − α) g n Δt + α g Δt/2). Velocity Verlet integrates a
constant force exactly: measured error 5e-15 relative; bound 1e-12. Planted fault caught:
the damping force halved (error 0.18 at α = 0.3)."""

import numpy as np

from tibpm.engine import Gravity, LocalDamping, Simulation
from tibpm.laws import make_law
from tibpm.sample.system import build_system

G, ALPHA, DT, STEPS = 9.81, 0.3, 1e-4, 200


def test_damped_free_fall_accelerates_at_one_minus_alpha_g(taichi):
    system = build_system(np.zeros((1, 3)), [1e-3], 1000.0, 1.0,
                          np.array([[-1.0] * 3, [1.0] * 3]))
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), DT, tangential=False,
                     terms=[Gravity((0, 0, -G)), LocalDamping(ALPHA)])
    sim.step(STEPS)
    v = sim.state()["velocity"][0]
    slow = (1 - ALPHA) * G * STEPS * DT + ALPHA * G * DT / 2
    assert abs(v[0]) == 0.0 and abs(v[1]) == 0.0
    assert abs(-v[2] / slow - 1) <= 1e-12, (v[2], -slow)
