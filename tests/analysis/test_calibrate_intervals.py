"""Intervals of the time-domain fit (calibrate-time) and the bootstrap over data points, on
synthetic data from material 1 with known 2 % relative Gaussian noise. No Taichi."""

import json

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.fit_arms import fit_maxwell
from tibpm.analysis.time_domain import TimeData, fit_relaxation, time_residuals
from tibpm.analysis.uncertainty import (covariance_from_residuals, frequency_bootstrap,
                                        parameter_covariance)
from tibpm.cli.calibrate_time import main as calibrate_time
from tibpm.cli.calibrate import main as calibrate
from tibpm.io.paramfile import read_param_file

from factories import noisy_sweep_csv

M1 = ve.MATERIAL_1
OMEGA = np.geomspace(0.6, 632.4, 16)
TIMES = np.geomspace(1e-6, 1e2, 40)
MU10 = float(ve.dynamic_viscosity("maxwell", M1, 10.0))
ETA0 = ve.zero_shear_viscosity("maxwell", M1)


def _eta0(p):
    return ve.zero_shear_viscosity("maxwell", p)


def _mu10(p):
    return ve.dynamic_viscosity("maxwell", p, 10.0)


def _relaxation(rng, noise=0.02, factor=1.0):
    return factor * ve.relaxation_modulus("maxwell", M1, TIMES) * (
        1 + noise * rng.standard_normal(TIMES.size))


def _write(path, g, name="G(t) [Pa]"):
    np.savetxt(path, np.c_[TIMES, g], delimiter=",", header=f"time [s],{name}", comments="")
    return str(path)


def test_time_domain_intervals_cover_eta0_and_mu10():
    """Relaxation data (40 times, 1 µs-100 s), 4-arm fits: the covariance intervals of η₀ and
    μ′(10) cover the truth. Measured on these 40 sets: 90 % (μ′(10)), 92.5 % (η₀), σ median
    0.0199 (the 0.02 put in; 0.013-0.031). Planted: the residuals of the intervals absolute
    (G_model − G) instead of relative: σ in Pa, fails."""
    rng = np.random.default_rng(11)
    hits, n, sigma = np.zeros(2), 40, []
    for _ in range(n):
        g = _relaxation(rng)
        fit = fit_relaxation(TIMES, g, 4, n_starts=0)
        data = TimeData("relaxation", "G", TIMES, g)
        resid, rows = time_residuals(data)
        cov = covariance_from_residuals("maxwell", fit.shear_params, resid)
        sigma.append(cov.sigma)
        for j, (f, truth) in enumerate(((_mu10, MU10), (_eta0, ETA0))):
            _, lo, hi = cov.interval(f)
            hits[j] += lo <= truth <= hi
    assert 0.018 < np.median(sigma) < 0.022
    assert np.all(hits / n >= 0.85), hits / n


def test_tensile_data_give_the_shear_law_intervals():
    """E(t) = 3 G(t) (ν = 0.5): the same relative data, so the same intervals of the shear law.
    Planted: time_residuals without the tensile factor: σ of order 1, fails."""
    g = _relaxation(np.random.default_rng(4))
    out = []
    for modulus, factor in (("G", 1.0), ("E", 3.0)):
        fit = fit_relaxation(TIMES, factor * g, 4, modulus=modulus, n_starts=0)
        resid, _ = time_residuals(TimeData("relaxation", modulus, TIMES, factor * g))
        cov = covariance_from_residuals("maxwell", fit.shear_params, resid)
        out.append(cov.interval(_eta0))
    np.testing.assert_allclose(np.ravel(out[0]), np.ravel(out[1]), rtol=1e-9)   # 7e-11


def test_calibrate_time_writes_the_intervals(tmp_path, capsys):
    path = _write(tmp_path / "relax.csv", _relaxation(np.random.default_rng(7)))
    out = tmp_path / "r.toml"
    assert calibrate_time([path, "--arms", "4", "--json", "--out", str(out),
                           "--bootstrap", "20"]) == 0
    u = json.loads(capsys.readouterr().out)["uncertainty"]
    assert u["level"] == 0.95 and "Jacobian" in u["method"]
    assert set(u["parameters"]) == {f"{k}[{i}]" for k in ("k", "mu") for i in range(4)} | {"k_e"}
    for est in (u, u["bootstrap"]):
        for key, truth in (("zero_shear_viscosity", ETA0), ("mu_10", MU10)):
            assert est[key]["low"] < est[key]["value"] < est[key]["high"]
            assert est[key]["high"] / est[key]["low"] < 1.6   # measured η₀ 1.37 (cov), 1.42
    assert "bootstrap over data points (residuals): " in u["bootstrap"]["method"]
    assert len(u["relaxation_modulus"]["low"]) == TIMES.size
    _, _, meta = read_param_file(out)
    assert meta["zero_shear_viscosity_interval_material"] == [
        u["zero_shear_viscosity"]["low"], u["zero_shear_viscosity"]["high"]]
    assert len(meta["covariance"]["log_covariance"]) == 9
    assert set(meta["parameter_intervals_bootstrap_material"]) == set(u["parameters"])
    assert calibrate_time([path, "--arms", "4"]) == 0
    assert "95 % intervals (Jacobian covariance): eta0" in capsys.readouterr().out


def test_residual_bootstrap_covers_and_is_as_wide_as_the_covariance():
    """16 noisy sweeps (16 points, 4 arms), 30 refits each: the residual bootstrap's 95 %
    intervals of μ′(10) and η₀ cover the truth, and are about as wide as the covariance ones
    (200 sets × 100 refits: results/calibration.md). Measured here: coverage 100 % (μ′(10)),
    94 % (η₀); median width ratio 0.93 and 0.83. Planted: the residuals not × sqrt(n/(n − p)):
    ratios × 0.85 (η₀ 0.71), fails."""
    rng = np.random.default_rng(3)
    ratios, hits = [], np.zeros(2)
    for i in range(16):
        gp, gpp = ve.moduli("maxwell", M1, OMEGA)
        gp = gp * (1 + 0.02 * rng.standard_normal(OMEGA.size))
        gpp = gpp * (1 + 0.02 * rng.standard_normal(OMEGA.size))
        fit = fit_maxwell(OMEGA, gp, gpp, arms=4, n_starts=0)
        cov = parameter_covariance("maxwell", fit.params, OMEGA, gp, gpp)
        boot = frequency_bootstrap("maxwell", fit.params, OMEGA, gp, gpp, 30, seed=i)
        assert boot.log_x.shape[0] == 30 and boot.kind == "residuals"
        row = []
        for j, (f, truth) in enumerate(((_mu10, MU10), (_eta0, ETA0))):
            _, lo_c, hi_c = cov.interval(f)
            _, lo_b, hi_b = boot.interval(f)
            hits[j] += lo_b <= truth <= hi_b
            row.append(np.log(hi_b / lo_b) / np.log(hi_c / lo_c))
        ratios.append(row)
    ratio = np.median(ratios, axis=0)
    assert np.all(hits / 16 >= 0.8), hits / 16
    assert np.all((ratio > 0.76) & (ratio < 1.15)), ratio


def test_pairs_bootstrap_resamples_the_data_rows():
    """The pairs kind: a resample is m rows drawn with replacement; with the lowest ω left out
    η₀ is an extrapolation, so its interval is wider than the covariance one (measured
    4.8× the width over 12 sets, results/calibration.md), μ′(10)'s about the same."""
    rng = np.random.default_rng(5)
    gp, gpp = ve.moduli("maxwell", M1, OMEGA)
    gp = gp * (1 + 0.02 * rng.standard_normal(OMEGA.size))
    gpp = gpp * (1 + 0.02 * rng.standard_normal(OMEGA.size))
    fit = fit_maxwell(OMEGA, gp, gpp, arms=4, n_starts=0)
    cov = parameter_covariance("maxwell", fit.params, OMEGA, gp, gpp)
    boot = frequency_bootstrap("maxwell", fit.params, OMEGA, gp, gpp, 40, kind="pairs")
    assert boot.widen == pytest.approx(np.sqrt(32 / 23))
    _, lo_c, hi_c = cov.interval(_mu10)
    _, lo_b, hi_b = boot.interval(_mu10)
    assert 0.6 < np.log(hi_b / lo_b) / np.log(hi_c / lo_c) < 2.0
    _, lo_c, hi_c = cov.interval(_eta0)
    _, lo_b, hi_b = boot.interval(_eta0)
    assert np.log(hi_b / lo_b) / np.log(hi_c / lo_c) > 1.2
    with pytest.raises(ValueError, match="bootstrap kind 'jackknife'"):
        frequency_bootstrap("maxwell", fit.params, OMEGA, gp, gpp, 2, kind="jackknife")


def test_calibrate_bootstrap_option(tmp_path, capsys):
    data = noisy_sweep_csv(tmp_path / "m1.csv", OMEGA, seed=8)
    out = tmp_path / "p.toml"
    assert calibrate([str(data), "--law", "maxwell", "--arms", "4", "--bootstrap", "20",
                      "--json", "--out", str(out)]) == 0
    b = json.loads(capsys.readouterr().out)["uncertainty"]["bootstrap"]
    assert b["mu_10"]["low"] < b["mu_10"]["value"] < b["mu_10"]["high"]
    assert len(b["storage"]["low"]) == OMEGA.size
    _, _, meta = read_param_file(out)
    assert "bootstrap over data points" in meta["bootstrap_method"]
    assert len(meta["mu_10_interval_bootstrap_material"]) == 2
    assert "covariance" in meta and "parameter_intervals_material" in meta
