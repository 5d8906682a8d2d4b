"""A sample compressed through Hertz walls (tibpm.mechanics.wall_compliance) against closed
forms: rigid walls give the ramp integral, an elastic law the root of the travel equation at
every time, a Maxwell arm the viscous steady stress μ v/h once the overlaps stop growing."""
import numpy as np
import pytest

from tibpm.laws import make_law
from tibpm.mechanics import linear_prediction as pp
from tibpm.mechanics.wall_compliance import hertz_column_coefficient, walled_ramp_stress

#: material 1 (the source's 4-arm set)
MATERIAL_1 = {"k": [3067.0, 13890.0, 3980000.0, 4065.6], "mu": [3711.0, 108.7, 63.1, 373.4],
              "k_e": 7422.8}

SPEED, HEIGHT = 0.012, 7.5e-3          # m/s, m
C_WALL = hertz_column_coefficient(5.49e7, 0.5e-3)


def test_rigid_walls_give_the_ramp_integral():
    """c = 0: σ = factor × (v/h) ∫_0^t G_law (the exponential update is exact for a linear
    strain; measured 5e-15)."""
    law = make_law("maxwell", MATERIAL_1)
    t = 0.05 * np.arange(1, 51) / 50
    sigma, strain = walled_ramp_stress(law, 0.3, SPEED, HEIGHT, 2, 0.0, t)
    assert np.allclose(sigma, pp.ramp_integral(law, t, 0.3) * SPEED / HEIGHT, rtol=5e-14, atol=0)
    assert np.allclose(strain, SPEED * t / HEIGHT, rtol=5e-15, atol=0)   # measured 2.2e-16


def test_elastic_law_meets_the_travel_equations_root():
    """An elastic law, σ = M ε: v t = σ h/M + n c σ^(2/3) at every time, solved here in
    closed form (Cardano, y = σ^(1/3)), to round-off (planted: one wall's overlap counted)."""
    k, factor, n = 5.0e4, 0.4, 2
    law = make_law("elastic", {"k": k})
    t = np.array([1e-5, 1e-4, 1e-3, 0.01, 0.05])
    sigma, _ = walled_ramp_stress(law, factor, SPEED, HEIGHT, n, C_WALL, t)
    m = factor * k
    expected = []
    for ti in t:   # (h/M) y³ + n c y² − v t = 0, the one positive root
        roots = np.roots([HEIGHT / m, n * C_WALL, 0.0, -SPEED * ti])
        y = max(r.real for r in roots if abs(r.imag) < 1e-9 * abs(r))
        expected.append(y ** 3)
    assert np.allclose(sigma, expected, rtol=3e-14, atol=0)   # measured 2.7e-15
    share = 1 - sigma / m * HEIGHT / (SPEED * t)
    assert np.all(np.diff(share) < 0) and share[-1] > 0   # the walls take the most at the start


def test_maxwell_arm_reaches_the_viscous_stress_once_the_overlaps_stop_growing():
    """One Maxwell arm (k, μ): far beyond τ = μ/k the stress is μ v/h with rigid walls and
    with Hertz walls alike (a constant overlap takes no rate), though early the walls take
    most of the travel: the walls err a viscous stress only while the load builds up."""
    k, mu, factor = 1.0e6, 10.0, 1.0     # τ = 10 µs
    law = make_law("maxwell", {"k": [k], "mu": [mu], "k_e": 0.0})
    t = np.concatenate([[2e-6, 1e-5], np.linspace(1e-4, 0.01, 100)])
    sigma, _ = walled_ramp_stress(law, factor, SPEED, HEIGHT, 2, 50 * C_WALL, t)
    rigid = pp.ramp_integral(law, t, factor) * SPEED / HEIGHT
    assert sigma[0] < 0.02 * rigid[0]      # measured 0.0061: the walls take nearly all
    assert sigma[-1] == pytest.approx(mu * SPEED / HEIGHT, rel=3e-14)   # measured 3.7e-15


def test_first_sample_converges_with_its_substeps():
    """A glassy law (τ = 10 µs, 100 µs) sampled every 0.2 ms: every sample at the default
    substeps (100 to the first, 4 after) within 1e-4 of 1000 and 40 (measured 3.4e-5, set by
    the first interval, where the overlap grows fastest)."""
    law = make_law("maxwell", {"k": [9.9e7, 9.5e5], "mu": [990.0, 95.0], "k_e": 5.0e4})
    t = 0.01 * np.arange(1, 51) / 50
    coarse, _ = walled_ramp_stress(law, 0.2, 0.01, 4.0e-3, 2, C_WALL / 20 ** (2 / 3), t)
    fine, _ = walled_ramp_stress(law, 0.2, 0.01, 4.0e-3, 2, C_WALL / 20 ** (2 / 3), t,
                                 substeps=40, first_substeps=1000)
    assert np.max(np.abs(coarse / fine - 1)) < 1e-4


def test_bad_times_are_refused_naming_them():
    law = make_law("elastic", {"k": 1.0e4})
    with pytest.raises(ValueError, match="times"):
        walled_ramp_stress(law, 1.0, SPEED, HEIGHT, 2, C_WALL, [0.0, 1e-3])
    with pytest.raises(ValueError, match="e_star"):
        hertz_column_coefficient(0.0, 1e-3)
