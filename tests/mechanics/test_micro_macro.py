"""Micro–macro factors: closed forms (tibpm.mechanics.micro_macro), the linear bond-network oracle
(tibpm.mechanics.network_solver) and the rheometer scene's measured β.

Facts checked:
- cubic slab of N layers, plate rotations held, periodic laterally, area-matched bonds:
  shear β = α(N−1)/(2N−3), compression β = 1 (A/L² in general) — the static network solve
  gives these to 1e-8, and the scene's elastic β run to 0.1 % for N = 4, 6, 12 and α = 1, 0.3
  (0.01 % in shear, which needs the static-mode inertia correction); these fail when the
  engine's normal or tangential geometry factor is halved;
- the infinite cubic lattice (fully periodic, rotations free): C44 = α/2, C11 = 1, C12 = 0,
  bulk 1/3, Poisson ratio 0 (closed form of physics.md, "Micro to macro").
"""

import math
import tomllib

import numpy as np
import pytest

from tibpm.mechanics.micro_macro import cubic_bulk_factors, cubic_slab_beta, slab_calibration_error

from factories import cubic_slab, periodic_cubic

RADIUS = 0.5e-3                  # m
LATERAL = (3, 3)                 # lateral cells: small, periodic
SCENE_TOL = 1e-3                 # 0.1 % on the scene's β
SHEAR_TOL = 1e-4                 # 0.01 % in shear: the inertia correction's static mode matters
                                 # (the affine mode z/H left 2–4.6e-4 here)


def _slab(layers, radius_mode="area_matched", fraction=1.0, lateral=LATERAL):
    return cubic_slab(layers, lateral, RADIUS, radius_mode, fraction)


@pytest.mark.parametrize("layers", [4, 6, 12])
@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_static_network_solve_gives_the_closed_form_slab_beta(layers, alpha):
    from tibpm.mechanics.network_solver import slab_response

    system, h, area = _slab(layers)
    for axis, mode in ((0, "shear"), (2, "compression")):
        beta = slab_response(system, 1, 2, axis, h, area, alpha=alpha).modulus
        expected = float(cubic_slab_beta(layers, alpha, mode))
        assert abs(beta / expected - 1) < 1e-8, (mode, layers, alpha, beta, expected)


def test_slab_beta_with_thin_bonds_scales_with_area():
    # R_b = r/2, L = 2r: A/L² = π/16 in both modes
    from tibpm.mechanics.network_solver import slab_response

    system, h, area = _slab(5, "fraction", 0.5)
    c = math.pi / 16
    for axis, mode in ((0, "shear"), (2, "compression")):
        beta = slab_response(system, 1, 2, axis, h, area, alpha=0.5).modulus
        assert abs(beta / float(cubic_slab_beta(5, 0.5, mode, c)) - 1) < 1e-8


def test_closed_form_values_and_bad_input():
    assert cubic_slab_beta(6, 1.0) == pytest.approx(5 / 9, rel=1e-15)
    assert np.allclose(cubic_slab_beta(np.array([4, 6, 12]), 0.3, "compression"), 1.0)
    # the slab converges to the bulk α/2 as 1/(2N − 3)
    big = cubic_slab_beta(10_001, 0.3)
    assert abs(big / 0.15 - 1 - 1 / (2 * 10_001 - 3)) < 1e-12
    # calibrating with the default slab (N = 6) under-predicts the bulk shear modulus by 10 %
    assert slab_calibration_error(5 / 9, 0.5) == pytest.approx(-0.1, rel=1e-12)
    for bad in (2, 4.5):
        with pytest.raises(ValueError, match="layers"):
            cubic_slab_beta(bad)
    with pytest.raises(ValueError, match="mode = 'twist'"):
        cubic_slab_beta(6, 1.0, "twist")


@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_periodic_cubic_lattice_bulk_factors(alpha):
    from tibpm.mechanics.network_solver import bulk_factors

    system = periodic_cubic((4, 4, 4), RADIUS)
    got = bulk_factors(system, alpha)
    want = cubic_bulk_factors(alpha)
    for key, value in want.items():
        assert abs(getattr(got, key) - value) < 1e-9, (key, getattr(got, key), value)
    assert got.coordination == 6.0
    c = got.stiffness
    np.testing.assert_allclose(c, np.diag([1, 1, 1, alpha / 2, alpha / 2, alpha / 2]),
                               atol=1e-12)     # measured 1.7e-16


def _scene(layers, alpha, mode):
    from tibpm.scenes.loader import find_scene, validate_scene

    with open(find_scene("oscillatory_shear"), "rb") as fh:
        data = tomllib.load(fh)
    data["packing"]["cells"] = [*LATERAL, layers]
    data["bonds"]["alpha"] = alpha
    data["run"]["mode"] = mode
    return validate_scene(data)


@pytest.mark.parametrize("mode", ["shear", "compression"])
@pytest.mark.parametrize("alpha", [1.0, 0.3])
@pytest.mark.parametrize("layers", [4, 6, 12])
def test_scene_beta_matches_the_analytic_slab(taichi, layers, alpha, mode):
    from tibpm.scenes import oscillatory_shear as osc

    scene = _scene(layers, alpha, mode)
    system, h, area = osc.build_slab(scene)
    beta, _ = osc.measure_beta(scene, system, h, area)
    expected = float(cubic_slab_beta(layers, alpha, mode))
    tol = SHEAR_TOL if mode == "shear" else SCENE_TOL
    assert abs(beta / expected - 1) <= tol, (
        f"{mode}, N = {layers}, α = {alpha}: scene β = {beta:.6f}, analytic {expected:.6f} "
        f"({(beta / expected - 1) * 100:+.4f} %, bound {tol * 100} %)")
