"""Closed-form laws of tibpm.analysis.viscoelastic against independent facts (no Taichi)."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad

from tibpm.analysis import viscoelastic as ve

M1 = ve.MATERIAL_1
INF = float("inf")


def test_no_taichi_import():
    code = ("import sys; import tibpm.analysis.viscoelastic, tibpm.analysis.frequency_fit, "
            "tibpm.analysis.rheodata, tibpm.io.paramfile; "
            "assert 'taichi' not in sys.modules, 'taichi imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_material1_seed_figures():
    # physics.md: mu'(10 rad/s) = 398.9 Pa s (seed: 399), sum(mu) = 4256.2 Pa s (seed: 4256)
    # bound: a 5-digit constant (measured 4.3e-4 Pa·s, its rounding)
    assert float(ve.dynamic_viscosity("maxwell", M1, 10.0)) == pytest.approx(398.86, abs=0.01)
    assert ve.zero_shear_viscosity("maxwell", M1) == pytest.approx(4256.2, rel=1e-12)
    # the direct sum formula of the seed
    k, mu = np.array(M1["k"]), np.array(M1["mu"])
    tau = mu / k
    direct = np.sum(mu / (1 + (10 * tau) ** 2))
    assert float(ve.dynamic_viscosity("maxwell", M1, 10.0)) == pytest.approx(direct, rel=1e-13)
    # mu' -> eta0 as omega -> 0, and the omega = 0 value is the limit
    assert float(ve.dynamic_viscosity("maxwell", M1, 1e-7)) == pytest.approx(4256.2, rel=1e-9)
    assert float(ve.dynamic_viscosity("maxwell", M1, 0.0)) == 4256.2


def test_maxwell_moduli_formula_and_limits():
    w = np.geomspace(1e-4, 1e8, 60)
    gp, gpp = ve.moduli("maxwell", M1, w)
    k, mu = np.array(M1["k"]), np.array(M1["mu"])
    x = w[:, None] * (mu / k)[None, :]
    np.testing.assert_allclose(gp, M1["k_e"] + np.sum(k * x ** 2 / (1 + x ** 2), axis=1), rtol=1e-13)
    np.testing.assert_allclose(gpp, np.sum(k * x / (1 + x ** 2), axis=1), rtol=1e-13)
    g0 = ve.complex_modulus("maxwell", M1, 0.0)
    assert g0 == M1["k_e"]
    ginf = ve.complex_modulus("maxwell", M1, 1e12)
    assert ginf.real == pytest.approx(M1["k_e"] + sum(M1["k"]), rel=1e-9)


@pytest.mark.parametrize("row", range(len(ve.BURGERS_SETS)))
def test_burgers_equals_its_maxwell_equivalent(row):
    b = ve.BURGERS_SETS[row]["params"]
    mx = ve.burgers_to_maxwell(b)
    assert len(mx["k"]) == 2 and mx["k_e"] == 0.0
    w = np.geomspace(1e-3, 1e5, 200)
    g_b = ve.complex_modulus("burgers", b, w)
    g_m = ve.complex_modulus("maxwell", mx, w)
    np.testing.assert_allclose(g_m.real, g_b.real, rtol=1e-12)
    np.testing.assert_allclose(g_m.imag, g_b.imag, rtol=1e-12)
    # the conditions of physics.md: rates are roots of the quadratic, G1+G2 = k_m, sum G tau = mu_m
    a = b["mu_m"] * b["mu_k"]
    bb = b["mu_m"] * b["k_k"] + b["mu_k"] * b["k_m"] + b["mu_m"] * b["k_m"]
    c = b["k_m"] * b["k_k"]
    for k, mu in zip(mx["k"], mx["mu"]):
        x = k / mu
        assert abs(a * x * x - bb * x + c) <= 1e-12 * (bb * x)
    assert sum(mx["k"]) == pytest.approx(b["k_m"], rel=1e-14)
    assert sum(mx["mu"]) == pytest.approx(b["mu_m"], rel=1e-14)
    # inverse map
    back = ve.maxwell_to_burgers(mx)
    for key in b:
        assert back[key] == pytest.approx(b[key], rel=1e-12)


def test_burgers_closed_form_moduli():
    # J' and J'' as in the seed's calibration slide
    b = ve.BURGERS_SETS[2]["params"]
    w = np.geomspace(0.1, 1e4, 40)
    j1 = 1 / b["k_m"] + b["k_k"] / (b["k_k"] ** 2 + (w * b["mu_k"]) ** 2)
    j2 = 1 / (w * b["mu_m"]) + w * b["mu_k"] / (b["k_k"] ** 2 + (w * b["mu_k"]) ** 2)
    gp, gpp = ve.moduli("burgers", b, w)
    np.testing.assert_allclose(gp, j1 / (j1 ** 2 + j2 ** 2), rtol=1e-13)
    np.testing.assert_allclose(gpp, j2 / (j1 ** 2 + j2 ** 2), rtol=1e-13)
    assert ve.zero_shear_viscosity("burgers", b) == b["mu_m"]
    assert float(ve.dynamic_viscosity("burgers", b, 1e-6)) == pytest.approx(b["mu_m"], rel=1e-10)  # 4.5e-13
    # a Burgers body is a fluid: G*(0) = 0
    assert ve.complex_modulus("burgers", b, 0.0) == 0


def test_relaxation_integral_is_sum_mu():
    # ∫0^∞ (G(t) − k_e) dt = Σ mu_i, numerically, in log time
    def integrand(u):
        t = math.exp(u)
        return (float(ve.relaxation_modulus("maxwell", M1, t)) - M1["k_e"]) * t

    val, err = quad(integrand, math.log(1e-13), math.log(1e4), limit=400, epsrel=1e-11)
    assert val == pytest.approx(4256.2, rel=1e-8)
    # and for a Burgers body: ∫ G dt = mu_m
    b = ve.BURGERS_SETS[0]["params"]
    val, _ = quad(lambda u: float(ve.relaxation_modulus("burgers", b, math.exp(u))) * math.exp(u),
                  math.log(1e-12), math.log(1e5), limit=400, epsrel=1e-11)
    assert val == pytest.approx(b["mu_m"], rel=1e-8)


def test_relaxation_modulus_values():
    t = np.array([0.0, 1e-3, 0.1, 10.0])
    g = ve.relaxation_modulus("maxwell", M1, t)
    assert g[0] == pytest.approx(M1["k_e"] + sum(M1["k"]), rel=1e-15)
    assert ve.relaxation_modulus("maxwell", M1, 1e6) == pytest.approx(M1["k_e"], rel=1e-15)
    b = ve.BURGERS_SETS[1]["params"]
    assert float(ve.relaxation_modulus("burgers", b, 0.0)) == pytest.approx(b["k_m"], rel=1e-14)
    assert float(ve.relaxation_modulus("elastic", {"k": 5.0}, 3.0)) == 5.0


def test_burgers_creep_limits():
    b = ve.BURGERS_SETS[0]["params"]
    k_m, mu_m, k_k, mu_k = b["k_m"], b["mu_m"], b["k_k"], b["mu_k"]
    assert float(ve.creep_compliance("burgers", b, 0.0)) == pytest.approx(1 / k_m, rel=1e-15)
    t_big = 1e4 * mu_k / k_k
    j = float(ve.creep_compliance("burgers", b, t_big))
    assert j - t_big / mu_m == pytest.approx(1 / k_m + 1 / k_k, rel=1e-12)
    # slope -> 1/mu_m; initial slope 1/mu_m + 1/mu_k
    h = 1e-9 * mu_k / k_k
    slope0 = (float(ve.creep_compliance("burgers", b, h)) - 1 / k_m) / h
    assert slope0 == pytest.approx(1 / mu_m + 1 / mu_k, rel=3e-7)   # measured 7.4e-8 (the step h)


def test_maxwell_creep_matches_burgers_and_limits():
    t = np.concatenate([[0.0], np.geomspace(1e-6, 1e4, 50)])
    for s in ve.BURGERS_SETS:
        b = s["params"]
        jb = ve.creep_compliance("burgers", b, t)
        jm = ve.creep_compliance("maxwell", ve.burgers_to_maxwell(b), t)
        np.testing.assert_allclose(jm, jb, rtol=1e-10)
    # material 1 (a solid): J(0) = 1/G_glassy, J(inf) = 1/k_e
    j = ve.creep_compliance("maxwell", M1, np.array([0.0, 1e7]))
    assert j[0] == pytest.approx(1 / (M1["k_e"] + sum(M1["k"])), rel=1e-14)
    assert j[1] == pytest.approx(1 / M1["k_e"], rel=1e-10)


def test_creep_relaxation_convolution_identity():
    # ∫0^t G(s) J(t − s) ds = t for any linear viscoelastic body
    for t in (1e-4, 0.05, 3.0):
        val, _ = quad(lambda s: float(ve.relaxation_modulus("maxwell", M1, s))
                      * float(ve.creep_compliance("maxwell", M1, t - s)),
                      0, t, points=[min(t, 1e-4)], limit=400, epsrel=1e-11, epsabs=0)
        assert val == pytest.approx(t, rel=1e-10)     # the quadrature's epsrel 1e-11


def test_elastic_law():
    w = np.array([0.0, 1.0, 1e3])
    gp, gpp = ve.moduli("elastic", {"k": 2e5}, w)
    np.testing.assert_array_equal(gp, 2e5)
    np.testing.assert_array_equal(gpp, 0.0)
    assert ve.zero_shear_viscosity("elastic", {"k": 2e5}) == 0.0
    assert float(ve.creep_compliance("elastic", {"k": 2e5}, 7.0)) == 1 / 2e5


def test_infinite_viscosity_limits_no_nan():
    w = np.array([0.0, 1e-3, 1.0, 1e6])
    # burgers with both dashpots locked is the spring k_m
    b = {"k_m": 3e4, "mu_m": INF, "k_k": 1e4, "mu_k": INF}
    gp, gpp = ve.moduli("burgers", b, w)
    np.testing.assert_array_equal(gp, 3e4)
    np.testing.assert_array_equal(gpp, 0.0)
    assert ve.burgers_to_maxwell(b) == {"k": [], "mu": [], "k_e": 3e4}
    # mu_m = inf: a Zener solid (spring k_m in series with a Kelvin element)
    z = {"k_m": 3e4, "mu_m": INF, "k_k": 1e4, "mu_k": 50.0}
    gz = ve.complex_modulus("burgers", z, w)
    gzm = ve.complex_modulus("maxwell", ve.burgers_to_maxwell(z), w)
    assert np.all(np.isfinite(gz))
    np.testing.assert_allclose(gz, gzm, rtol=1e-13)
    assert gz[0] == pytest.approx(3e4 * 1e4 / 4e4, rel=1e-14)
    # mu_k = inf: the Maxwell element alone
    mm = {"k_m": 3e4, "mu_m": 100.0, "k_k": 1e4, "mu_k": INF}
    np.testing.assert_allclose(ve.complex_modulus("burgers", mm, w),
                               ve.complex_modulus("maxwell", {"k": [3e4], "mu": [100.0], "k_e": 0},
                                                  w), rtol=1e-14)
    # maxwell arm with mu = inf is a spring k_i at every omega
    p = {"k": [1e3, 2e3], "mu": [INF, 10.0], "k_e": 5.0}
    g = ve.complex_modulus("maxwell", p, w)
    ref = ve.complex_modulus("maxwell", {"k": [2e3], "mu": [10.0], "k_e": 1005.0}, w)
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g, ref, rtol=1e-14)
    assert np.all(np.isfinite(ve.dynamic_viscosity("maxwell", p, w)))
    assert np.all(np.isfinite(ve.relaxation_modulus("maxwell", p, [0.0, 1.0])))
    assert np.all(np.isfinite(ve.creep_compliance("maxwell", p, [0.0, 1.0, 1e3])))
    assert ve.zero_shear_viscosity("maxwell", p) == 10.0


def test_shapes():
    w2 = np.geomspace(1, 100, 6).reshape(2, 3)
    gp, gpp = ve.moduli("maxwell", M1, w2)
    assert gp.shape == gpp.shape == (2, 3)
    assert ve.complex_modulus("burgers", ve.BURGERS_SETS[0]["params"], 1.0).shape == ()
    assert ve.relaxation_modulus("burgers", ve.BURGERS_SETS[0]["params"], w2).shape == (2, 3)
    assert ve.creep_compliance("maxwell", M1, w2).shape == (2, 3)
    with pytest.raises(ValueError, match="omega"):
        ve.moduli("maxwell", M1, [-1.0])


def test_check_params_normalises():
    p = ve.check_params("maxwell", {"k": (1, np.float32(2.5)), "mu": np.array([3.0, INF]),
                                    "k_e": 0})
    assert p == {"k": [1.0, 2.5], "mu": [3.0, INF], "k_e": 0.0}
    assert all(type(x) is float for x in p["k"] + p["mu"]) and type(p["k_e"]) is float
    assert ve.check_params("maxwell", {"k": [], "mu": [], "k_e": 1.0})["k"] == []
    assert ve.check_params("elastic", {"k": 1e12}) == {"k": 1e12}
    b = ve.check_params("burgers", {"k_m": 1e12, "mu_m": INF, "k_k": 2, "mu_k": 3})
    assert b["mu_m"] == INF
    src = {"k": [1.0], "mu": [2.0], "k_e": 0.0}
    out = ve.check_params("maxwell", src)
    out["k"].append(5.0)
    assert src["k"] == [1.0]  # a copy


@pytest.mark.parametrize("law, params, needle", [
    ("kelvin", {"k": 1.0}, "kelvin"),
    ("elastic", {"k": 1.0, "kk": 2.0}, "'kk'"),
    ("burgers", {"k_m": 1.0, "mu_m": 1.0, "k_k": 1.0}, "'mu_k'"),
    ("burgers", {"k_m": "abc", "mu_m": 1.0, "k_k": 1.0, "mu_k": 1.0}, "'k_m'"),
    ("burgers", {"k_m": True, "mu_m": 1.0, "k_k": 1.0, "mu_k": 1.0}, "'k_m'"),
    ("burgers", {"k_m": 1.0, "mu_m": -2.0, "k_k": 1.0, "mu_k": 1.0}, "'mu_m'"),
    ("burgers", {"k_m": 1.0, "mu_m": 2.0, "k_k": 0.0, "mu_k": 1.0}, "'k_k'"),
    ("burgers", {"k_m": 1.0, "mu_m": 2.0, "k_k": 1.0, "mu_k": float("nan")}, "'mu_k'"),
    ("elastic", {"k": INF}, "'k'"),
    ("maxwell", {"k": [1.0, 2.0], "mu": [1.0], "k_e": 0.0}, "same length"),
    ("maxwell", {"k": [1.0, -2.0], "mu": [1.0, 1.0], "k_e": 0.0}, "'k[1]'"),
    ("maxwell", {"k": [1.0], "mu": [0.0], "k_e": 0.0}, "'mu[0]'"),
    ("maxwell", {"k": [1.0], "mu": [1.0], "k_e": -1.0}, "'k_e'"),
    ("maxwell", {"k": [1.0], "mu": [1.0], "k_e": INF}, "'k_e'"),
    ("maxwell", {"k": 1.0, "mu": [1.0], "k_e": 0.0}, "'k'"),
    ("maxwell", {"k": [1.0], "mu": [1.0]}, "'k_e'"),
])
def test_check_params_errors_name_the_key(law, params, needle):
    with pytest.raises(ValueError) as exc:
        ve.check_params(law, params)
    assert needle in str(exc.value)


def test_check_params_error_shows_value():
    with pytest.raises(ValueError, match=r"'mu_m'.*-2\.5"):
        ve.check_params("burgers", {"k_m": 1.0, "mu_m": -2.5, "k_k": 1.0, "mu_k": 1.0})


def test_law_parameters_table():
    # the registry's laws (a test may register more)
    assert {"elastic", "burgers", "maxwell", "kelvin_voigt"} <= set(ve.LAW_PARAMETERS)
    assert set(ve.LAW_PARAMETERS["burgers"]) == {"k_m", "mu_m", "k_k", "mu_k"}
    assert set(ve.LAW_PARAMETERS["maxwell"]) == {"k", "mu", "k_e"}
    for s in ve.BURGERS_SETS:
        ve.check_params("burgers", s["params"])
        assert s["omega_min"] < s["omega_max"]
    ve.check_params("maxwell", M1)
