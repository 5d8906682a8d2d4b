"""The oscillating layer with inertia (tibpm.mechanics.layer_wave) against its closed forms and
against the exact discrete response of a cubic slab (tibpm.mechanics.network_solver); no Taichi.

Facts checked:
- G* kH cot kH: → G*(1 − (kH)²/3) as ω → 0, zero at kH = π/2, pole at kH = π (elastic layer);
- the slab model (bulk factor, effective thickness, plate-side mass) is exact as ω → 0 and
  within 0.5 % of the exact lattice response of a 16-layer cubic slab up to 0.8 ω₁ away from the
  driven face's zero, shear and compression; the naive continuum (slab β over H, free mass
  only) is off by more, which is why the corrections are there;
- resonance_frequency finds the root of Re(1/G*) of a damped oscillator to 1e-4;
- the rheometer's static-mode inertia correction leaves an error of order (ω/ω₁)⁴ (the affine one
  order 2 in shear).
"""

import numpy as np
import pytest

from tibpm.mechanics.layer_wave import (dispersion_bound, layer_modulus, resonance_frequency,
                                       slab_wave_modulus)

from factories import cubic_slab


def test_layer_modulus_closed_form_points():
    g, rho, h = 1.0e4, 1000.0, 0.01
    c = np.sqrt(g / rho)
    w = np.array([1e-3, 0.5 * np.pi * c / h])
    out = layer_modulus(g, rho, h, w)
    assert out[0].real == pytest.approx(g * (1 - (w[0] * h / c) ** 2 / 3), rel=1e-12)
    assert abs(out[1]) < 1e-9 * g                          # zero at kH = π/2
    near_pole = layer_modulus(g, rho, h, np.pi * c / h * (1 - 1e-6))
    assert abs(near_pole) > 1e5 * g
    with pytest.raises(ValueError, match="density = -1"):
        layer_modulus(g, -1.0, h, w)


def _cubic_slab(layers):
    return cubic_slab(layers)


@pytest.mark.parametrize("mode, axis", [("shear", 0), ("compression", 2)])
def test_slab_wave_model_against_exact_lattice(mode, axis):
    from tibpm.mechanics.network_solver import bond_operators, slab_response
    from tibpm.mechanics.micro_macro import cubic_bulk_factors, cubic_slab_beta

    layers = 16
    s, h, area = _cubic_slab(layers)
    bulk = cubic_bulk_factors()["shear_factor" if mode == "shear" else "uniaxial_strain_factor"]
    beta = float(cubic_slab_beta(layers, 1.0, mode))
    rho = s.mass.sum() / np.prod(s.box_size)
    free = s.mass[s.group == 0].sum()
    g_law = 1.0e4 * (1 + 0.05j)
    w1 = np.pi / (h * bulk / beta) * np.sqrt(bulk * abs(g_law) / rho)
    ops = bond_operators(s)
    worst_model, worst_naive = 0.0, 0.0
    for f in (1e-4, 0.3, 0.8):
        w = f * w1
        exact = slab_response(s, 1, 2, axis, h, area, law_modulus=g_law, omega=w,
                              ops=ops).modulus
        model = slab_wave_modulus(g_law, w, rho, h, area, free, beta, bulk)
        naive = layer_modulus(beta * g_law, rho, h, w)
        worst_model = max(worst_model, abs(model - exact) / abs(exact))
        worst_naive = max(worst_naive, abs(naive - exact) / abs(exact))
        if f == 1e-4:
            assert abs(model / (beta * g_law) - 1) < 1e-7     # measured 3.1e-8
    assert worst_model < 5e-3, worst_model
    # bound: the model beats the naive layer by 2× at least, a comparison, not an accuracy
    assert worst_naive > 2 * worst_model, (worst_naive, worst_model)
    assert dispersion_bound(1.0, layers - 1) == pytest.approx(np.pi ** 2 / 24 / 15 ** 2, rel=1e-12)


def test_resonance_frequency_of_a_damped_oscillator():
    w0, zeta = 100.0, 0.02
    w = np.array([97.0, 100.0, 103.0])
    g = 1.0 / (w0 ** 2 - w ** 2 + 2j * zeta * w0 * w)          # a compliance-like response
    assert resonance_frequency(w, 1 / g) == pytest.approx(w0, rel=1e-12)    # measured 3e-16
    with pytest.raises(ValueError, match="three samples"):
        resonance_frequency(w[:2], g[:2])


@pytest.mark.parametrize("mode, axis", [("shear", 0), ("compression", 2)])
def test_static_mode_inertia_correction_leaves_fourth_order(mode, axis):
    # the rheometer's correction ω² (Σ m ψ² + I ϑ²) H/A with the static mode ψ, ϑ: the exact
    # lattice response's remaining G′ error falls 16× per halving of ω/ω₁ (order 4); the
    # affine mode z/H it replaced leaves order 2 in shear (results/rheometer_error.md)
    from tibpm.mechanics.network_solver import bond_operators, slab_response

    s, h, area = _cubic_slab(6)
    ops = bond_operators(s)
    static = slab_response(s, 1, 2, axis, h, area, ops=ops)
    free = s.group == 0
    z = s.position[:, 2]
    affine = float(np.sum(s.mass[free] * ((z[free] - z.min()) / h) ** 2))
    k = 1.0e4
    g0 = static.modulus * k
    w1 = np.pi / h * np.sqrt(g0 / (s.mass[free].sum() / (area * h)))
    errs = {}
    for q in (20.0, 40.0):
        w = w1 / q
        g = slab_response(s, 1, 2, axis, h, area, law_modulus=k, omega=w, ops=ops).modulus.real
        errs[q] = [abs(g + w ** 2 * m * h / area - g0) / g0 for m in (static.mode_mass, affine)]
    order_static = np.log2(errs[20.0][0] / errs[40.0][0])
    order_affine = np.log2(errs[20.0][1] / errs[40.0][1])
    assert abs(order_static - 4) < 0.01, order_static      # measured 3.3e-3
    if mode == "shear":
        assert abs(order_affine - 2) < 0.2, order_affine
    assert errs[20.0][0] < 3e-5
