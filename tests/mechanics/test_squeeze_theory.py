"""The squeeze-flow references against the figures of the physics reference and their limits.

Planted fault, seen to fail here: the upper-convected terms 2ε̇τ dropped from the Lodge ODEs
(the two tests of the quoted figures fail)."""

import numpy as np
import pytest

from tibpm.mechanics import flowing_volumes as fv
from tibpm.mechanics import squeeze_theory as sq

GRAVITY_FLOW = dict(k=[2000.0, 20000.0], mu=[80.0, 30.0], k_e=0.0)
MATERIAL_1 = dict(k=[3067.0, 13890.0, 3980000.0, 4065.6], mu=[3711.0, 108.7, 63.1, 373.4],
                  k_e=7422.8)


def test_lodge_gravity_flow_fluid_matches_the_quoted_viscosities():
    h0, v, volume = 0.01, 0.002, np.pi * 0.005 ** 2 * 0.01
    ratio = np.array([0.9, 0.7, 0.5, 0.4])
    t = np.concatenate([[0.0], (1 - ratio) * h0 / v])
    h = sq.gap(h0, v, t)
    force = sq.plate_force(sq.lodge_stress(**GRAVITY_FLOW, h0=h0, speed=v, t=t), volume, h)
    eta = sq.apparent_viscosity(force, v, volume, h)[1:]
    # the quoted figures are rounded to 0.1 Pa·s
    np.testing.assert_allclose(eta, [108.6, 108.2, 107.6, 107.0], atol=0.06)


def test_lodge_over_linear_material_1_matches_the_quoted_ratios():
    h0, v = 7.5e-3, 0.012
    strain = np.array([0.01, 0.03, 0.1, 0.3, 0.5])
    t = np.concatenate([[0.0], strain * h0 / v])
    lodge = sq.lodge_stress(**MATERIAL_1, h0=h0, speed=v, t=t)[1:]
    linear = sq.linear_stress(**MATERIAL_1, h0=h0, speed=v, t=t)[1:]
    np.testing.assert_allclose(lodge / linear, [1.003, 1.0075, 1.021, 1.083, 1.235], atol=6e-4)


def test_lodge_newtonian_limit_is_the_incompressible_squeeze_force():
    """λ = 1 µs at η = 110 Pa·s: Wi ≤ 1e-6 here, so F = 3η|ḣ|V/h² at every gap (measured
    1.9e-6 relative from the fifth gap on; bound 6e-6)."""
    eta, h0, v, volume = 110.0, 0.01, 0.002, 1e-6
    t = np.linspace(0.0, 3.0, 31)
    stress = sq.lodge_stress([eta / 1e-6], [eta], 0.0, h0, v, t)
    h = sq.gap(h0, v, t)
    ref = sq.newtonian_force(eta, v, volume, h)
    np.testing.assert_allclose(sq.plate_force(stress, volume, h)[5:], ref[5:], rtol=6e-6)


def test_linear_stress_is_the_boltzmann_integral_of_e_equals_2_1_plus_nu_g():
    """Against a quadrature of ∫ E(t − s) ε̇ ds at ν = 0.3."""
    h0, v, nu, t_end = 7.5e-3, 0.012, 0.3, 0.02
    s = np.linspace(0.0, t_end, 200001)
    k, mu = np.array(MATERIAL_1["k"]), np.array(MATERIAL_1["mu"])
    g = MATERIAL_1["k_e"] + np.sum(k * np.exp(-(t_end - s)[:, None] * k / mu), axis=1)
    quad = np.trapezoid(2 * (1 + nu) * g * v / h0, s)
    assert sq.linear_stress(**MATERIAL_1, h0=h0, speed=v, t=t_end, poisson=nu) == \
        pytest.approx(quad, rel=2e-6)


def test_lodge_refuses_decreasing_times():
    with pytest.raises(ValueError, match="increasing"):
        sq.lodge_stress(**GRAVITY_FLOW, h0=0.01, speed=0.002, t=[0.0, 2.0, 1.0])


def test_shelled_hull_volume_of_a_box_is_steiners_formula():
    """Centres on a 3 × 4 × 5 box's corners and faces, shell r: a b c + 2(ab + bc + ca) r
    + π(a + b + c) r² + (4π/3) r³ exactly (planted fault, the edge term dropped: fails)."""
    a, b, c, r = 3e-3, 4e-3, 5e-3, 0.5e-3
    g = np.stack(np.meshgrid(*[np.linspace(0, s, 4) for s in (a, b, c)], indexing="ij"),
                 -1).reshape(-1, 3)
    ref = a * b * c + 2 * (a * b + b * c + c * a) * r + np.pi * (a + b + c) * r ** 2 \
        + 4 * np.pi / 3 * r ** 3
    assert fv.shelled_hull_volume(g, r) == pytest.approx(ref, rel=1e-12)
    disc = np.sqrt((a * b + 2 * (a + b) * r + np.pi * r ** 2) / np.pi)
    assert sq.shelled_footprint_radius(g, r) == pytest.approx(disc, rel=1e-12)


def test_linear_stress_with_an_elastic_bulk_modulus_has_its_limits():
    """K → ∞: 3G (ν = ½, to 1e-7); K = 0 on the cubic lattice's own bulk 2G/3: E = 2G (ν = 0);
    an elastic solid (G = k_e, no bulk of its own): E = 9KG/(3K + G) to round-off."""
    h0, v = 7.5e-3, 0.012
    t = np.linspace(0.0, 0.03 * h0 / v, 41)
    linear = sq.linear_stress(**MATERIAL_1, h0=h0, speed=v, t=t)[1:]
    stiff = sq.linear_stress_elastic_bulk(**MATERIAL_1, bulk=1e12, h0=h0, speed=v, t=t)[1:]
    np.testing.assert_allclose(stiff / linear, 1.0, atol=1e-7)
    none = sq.linear_stress_elastic_bulk(**MATERIAL_1, bulk=0.0, h0=h0, speed=v, t=t)[1:]
    np.testing.assert_allclose(none / linear, 2.0 / 3.0, rtol=1e-9)
    g, bulk = 1e4, 2e4
    solid = sq.linear_stress_elastic_bulk([1.0], [1e-30], g, bulk, h0, v, t, bond_bulk=0.0)
    young = 9 * bulk * g / (3 * bulk + g)
    np.testing.assert_allclose(solid[1:], young * v * t[1:] / h0, rtol=1e-12)
