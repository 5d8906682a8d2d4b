"""Rolling resistance (the spring–dashpot–slider of LAMMPS ``rolling sds``,
:class:`tibpm.engine.RollingResistance`) on a sphere released at rest on an incline, μ = 0.5
(it cannot slide below tan θ = 0.5), μ_r = 0.1. The slider holds at most the torque
μ_r R* F_n, so the sphere stays at rest while tan θ ≤ μ_r r/a (a = r − δ/2 the lever arm of the
tangential force, δ the static Hertz overlap under m g cos θ) and rolls above it with
a = g (sin θ − μ_r (r/a) cos θ)/(1 + I/(m a²)), I = (2/5) m r². The rolling spring starts
unloaded, so a released sphere first rolls freely for a fraction of a millisecond, then the
slider decelerates it (by the same formula, negative below the threshold). Checked, tan θ in
units of the threshold: at 1.01 it accelerates, a within 2 % of the formula (measured 0.6 %);
at 0.99 it decelerates by the formula (2 %) and after 0.1 s rests (speed below 1e-6 m/s, it
would be 1.2e-3 m/s at 1.01; measured 3.9e-13 m/s, bound 1e-9); at 2 the acceleration within
1e-5 (measured 2.5e-6). Without rolling resistance the
sphere rolls at any angle (tests/engine/test_walls.py)."""

import math

import pytest

from tibpm.engine import RollingResistance

from test_walls import MAT, RHO, G, R, incline_acceleration, static_overlap  # noqa: E402

MU, MU_R = 0.5, 0.1
ROLLING = RollingResistance(friction=MU_R)


def lever(theta):
    load = RHO * 4 / 3 * math.pi * R ** 3 * G * math.cos(theta)
    return R - 0.5 * static_overlap(load)


def threshold():
    """θ_c with tan θ_c = μ_r r / a(θ_c) (a fixed point; a depends on θ only through δ)."""
    theta = math.atan(MU_R)
    for _ in range(5):
        theta = math.atan(MU_R * R / lever(theta))
    return theta


def predicted(theta):
    a = lever(theta)
    return G * (math.sin(theta) - MU_R * R / a * math.cos(theta)) / (1 + 0.4 * R * R / (a * a))


def test_rolling_threshold(taichi):
    theta_c = threshold()
    below = math.atan(0.99 * math.tan(theta_c))
    above = math.atan(1.01 * math.tan(theta_c))
    a_above, v_above = incline_acceleration(above, MU, ROLLING)
    assert a_above > 0 and abs(a_above / predicted(above) - 1) < 0.02, a_above
    a_below, _ = incline_acceleration(below, MU, ROLLING)
    assert a_below < 0 and abs(a_below / predicted(below) - 1) < 0.02, a_below
    _, v_rest = incline_acceleration(below, MU, ROLLING, samples=200)
    assert abs(v_rest) < 1e-9, v_rest      # measured 3.9e-13 m/s: at rest to round-off


def test_rolling_with_resistance_above_threshold(taichi):
    theta = math.atan(2 * math.tan(threshold()))
    a, _ = incline_acceleration(theta, MU, ROLLING)
    assert abs(a / predicted(theta) - 1) < 1e-5, (a, predicted(theta))     # measured 2.5e-6


def test_bad_rolling_resistance_is_named():
    with pytest.raises(ValueError, match="friction"):
        RollingResistance(friction=0.0)
    with pytest.raises(ValueError, match="damping"):
        RollingResistance(friction=0.1, damping=-1.0)
