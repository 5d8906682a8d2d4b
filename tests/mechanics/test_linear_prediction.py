"""The exact process predictions (tibpm.mechanics.linear_prediction) against hand-derived cases:
one Maxwell arm under a ramp and a hold, an elastic law under any piecewise-linear history, the
mode factors of an isotropic stiffness, the column's creep, and the seed's figures."""

import numpy as np
import pytest

from tibpm.mechanics import linear_prediction as pp
from tibpm.laws import make_law

from factories import cubic_cup, periodic_cubic

MATERIAL_1 = {"k": [3067.0, 13890.0, 3980000.0, 4065.6], "mu": [3711.0, 108.7, 63.1, 373.4],
              "k_e": 7422.8}


def test_one_maxwell_arm_ramp_then_hold():
    """σ = ε̇ μ (1 − e^{−t/τ}) during the ramp, ε̇ μ (e^{−(t−t₁)/τ} − e^{−t/τ}) after it (by
    hand: ∫ k e^{−(t−s)/τ} ε̇ ds), times the factor; to 1e-12 relative."""
    k, mu, rate, t1, factor = 2.0e4, 3.0e3, 1.6, 0.2, 0.8
    law = make_law("maxwell", {"k": [k], "mu": [mu], "k_e": 0.0})
    tau = mu / k
    t = np.linspace(0.0, 1.5, 301)
    knots_t, knots_e = pp.compress_hold_knots(rate, t1)
    got = pp.stress_history(law, knots_t, knots_e, t, factor)
    want = np.where(t <= t1, rate * mu * (1 - np.exp(-t / tau)),
                    rate * mu * (np.exp(-(t - t1) / tau) - np.exp(-t / tau))) * factor
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * abs(want).max())


def test_elastic_law_follows_the_strain():
    """An elastic law gives σ = factor k ε(t) for a history with a jump, ramps and a hold."""
    law = make_law("elastic", {"k": 5.0e4})
    tk, ek = [0.1, 0.3, 0.5, 0.9], [0.01, 0.03, -0.02, 0.0]
    t = np.linspace(0.0, 1.2, 97)
    want = np.where(t >= 0.1, 1.5 * 5.0e4 * np.interp(t, tk, ek), 0.0)
    got = pp.stress_history(law, tk, ek, t, 1.5)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-11)     # measured 4.3e-12 Pa of 2e3 Pa


def test_superposition_against_quadrature():
    """Material 1 under a zig-zag history: the exact sum against a fine midpoint quadrature of
    ∫ M(t − s) ε̇(s) ds (a check of the segment bookkeeping): measured 2.2e-13 relative, the
    quadrature's round-off over 4e5 terms; bound 1e-12."""
    law = make_law("maxwell", MATERIAL_1)
    tk, ek = np.array([0.0, 0.05, 0.2, 0.3]), np.array([0.0, 0.02, 0.005, 0.005])
    t_end = 0.4
    s = (np.arange(400000) + 0.5) * (t_end / 400000)
    seg = np.searchsorted(tk, s) - 1
    rate = np.where(s < tk[-1], (np.diff(ek) / np.diff(tk))[np.minimum(seg, 2)], 0.0)
    want = np.sum(pp.relaxation_modulus(law, t_end - s) * rate) * (t_end / 400000)
    got = pp.stress_history(law, tk, ek, [t_end])[0]
    assert abs(got / want - 1) < 1e-12, (got, want)


def test_mode_factors_of_an_isotropic_solid():
    """Isotropic C with Lamé λ, G (per unit law modulus): shear G, uniaxial strain λ + 2G,
    uniaxial stress E = G(3λ + 2G)/(λ + G), Trouton 3G."""
    lam, g = 0.7, 0.4
    c = np.zeros((6, 6))
    c[:3, :3] = lam
    c[np.arange(3), np.arange(3)] = lam + 2 * g
    c[np.arange(3, 6), np.arange(3, 6)] = g
    assert pp.mode_factor(c, "shear") == pytest.approx(g, rel=1e-14)
    assert pp.mode_factor(c, "uniaxial_strain") == pytest.approx(lam + 2 * g, rel=1e-14)
    assert pp.mode_factor(c, "uniaxial_stress") == pytest.approx(g * (3 * lam + 2 * g) / (lam + g),
                                                                 rel=1e-12)
    assert pp.mode_factor(c, "trouton") == pytest.approx(3 * g, rel=1e-14)
    with pytest.raises(ValueError, match="mode = 'bulk'"):
        pp.mode_factor(c, "bulk")


def test_column_settlement():
    """Elastic: ρ g H²/(2M); one Maxwell arm: ρ g H²/2 (1/k + t/μ)/factor (J = 1/k + t/μ)."""
    rho, g, h = 600.0, 9.81, 0.01
    assert pp.elastic_column_settlement(rho, g, h, 2.0e4) == pytest.approx(
        rho * g * h * h / 4.0e4, rel=1e-15)
    law = make_law("maxwell", {"k": [2.0e4], "mu": [100.0], "k_e": 0.0})
    t = np.array([0.0, 0.5, 2.0])
    want = rho * g * h * h / 2 * (1 / 2.0e4 + t / 100.0) / 0.5
    assert np.allclose(pp.column_settlement(law, rho, g, h, t, 0.5), want, rtol=1e-9)


def test_seed_heuristics_and_relaxation_viscosity():
    """Material 1: μ′(10 rad/s) = 398.9 Pa·s, Σμ = 4256.2 Pa·s (physics.md); the relaxed stress
    of a short ramp and a long hold, integrated by relaxation_viscosity, tends to
    Σ μ_i τ_i (1 − e^{−t₁/τ_i})/t₁ (by hand) within 1e-4."""
    law = make_law("maxwell", MATERIAL_1)
    assert pp.dynamic_viscosity(law, 10.0) == pytest.approx(398.9, abs=0.05)
    assert pp.zero_shear_viscosity(law) == pytest.approx(4256.2, rel=1e-12)
    rate, t1 = 1.6, 0.01
    t = np.concatenate([np.linspace(0, t1, 11), t1 + np.geomspace(1e-7, 40.0, 200000)])
    sigma = pp.stress_history(law, *pp.compress_hold_knots(rate, t1), t)
    k, mu = np.array(MATERIAL_1["k"]), np.array(MATERIAL_1["mu"])
    tau = mu / k
    want = np.sum(mu * tau * (1 - np.exp(-t1 / tau))) / t1
    got = pp.relaxation_viscosity(t, sigma, t1, rate * t1)
    assert got == pytest.approx(want, rel=1e-8)     # measured 1.6e-9
    assert pp.ramp_relaxation_limit(law, t1) == pytest.approx(want, rel=1e-12)


def test_kelvin_voigt_has_no_prony_series():
    law = make_law("kelvin_voigt", {"k": 1.0e4, "mu": 10.0})
    with pytest.raises(ValueError, match="kelvin_voigt"):
        pp.stress_history(law, [0.0, 1.0], [0.0, 0.1], [0.5])


def test_parallel_bulk_adds_k_c_times_the_strain():
    """An elastic K_c in parallel adds K_c ε(t) to the stress of any history (by hand)."""
    law = make_law("maxwell", {"k": [2.0e4], "mu": [3.0e3], "k_e": 0.0})
    tk, ek = [0.0, 0.2, 0.5], [0.0, 0.02, 0.01]
    t = np.linspace(-0.1, 1.0, 111)
    base = pp.stress_history(law, tk, ek, t, 0.8)
    got = pp.stress_history(law, tk, ek, t, 0.8, bulk=5.0e4)
    want = base + 5.0e4 * np.where(t >= 0, np.interp(t, tk, ek), 0.0)
    assert np.allclose(got, want, rtol=1e-13, atol=1e-9)


def test_column_with_parallel_bulk_is_a_zener_solid():
    """One Maxwell arm (k, μ) × factor in parallel with K_c: a standard linear solid, whose
    creep under a step load is J(t) = 1/K_c − (1/K_c − 1/(K_c + fk)) e^{−t/τ_c},
    τ_c = τ (K_c + fk)/K_c (by hand, τ = μ/k); the settlement ρ g H²/2 J(t) to 1e-10."""
    k, mu, factor, kc = 2.0e4, 80.0, 1.3, 1.0e3
    law = make_law("maxwell", {"k": [k], "mu": [mu], "k_e": 0.0})
    rho, g, h = 524.0, 9.81, 0.02
    t = np.linspace(0.0, 2.0, 201)
    tau_c = mu / k * (kc + factor * k) / kc
    j = 1 / kc - (1 / kc - 1 / (kc + factor * k)) * np.exp(-t / tau_c)
    got = pp.column_settlement(law, rho, g, h, t, factor, bulk=kc)
    assert np.allclose(got, rho * g * h * h / 2 * j, rtol=1e-10, atol=0)   # values ~1e-3 m
    assert pp.confined_arms(law, factor, kc) == {"k_e": kc, "k": [factor * k],
                                                 "mu": [factor * mu]}


@pytest.mark.parametrize("kind", ["nodal", "lps"])
def test_volumetric_term_adds_k_to_the_confined_modulus(kind):
    """The static oracle on the periodic cubic lattice (bonds' M = 1 per unit k): a volumetric
    term of K = r k adds r to the confined factor C33, exactly (affine: J − 1 = tr ε = −ε at
    every node, or θ = 3 × 2ε/6 = ε from the six axial bonds of LPS); in a 4 × 4 × 5 cup of
    the same lattice the nodal term's share K_c = K × (3 × 3)/(4 × 4): the hull of the centres
    over the cup's cross-section (by hand), 1e-12."""
    from tibpm.mechanics.network_solver import homogenise
    from tibpm.scenes import cup as process

    r = 7.3
    periodic = periodic_cubic((3, 3, 3))
    c0 = pp.mode_factor(homogenise(periodic), "uniaxial_strain")
    cr = pp.mode_factor(homogenise(periodic, bulk_ratio=r, volumetric_weights=kind),
                        "uniaxial_strain")
    assert c0 == pytest.approx(1.0, rel=1e-9)
    assert cr - c0 == pytest.approx(r, rel=1e-9)
    if kind == "nodal":
        from tibpm.engine.terms.nodal_volume import NodalVolume

        cup = cubic_cup((4, 4, 5))
        k = 2.0e4
        share = process.confined_term_modulus(cup, NodalVolume(k).linear_restoring(cup),
                                              (4e-3) ** 2)
        assert share == pytest.approx(k * 9 / 16, rel=1e-12)
