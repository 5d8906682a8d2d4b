"""Confidence intervals of a fit (linearised Jacobian covariance, Student t): on synthetic
data from material 1 with known 2 % relative Gaussian noise on G′ and G″, the 95 % intervals
of μ′(10 rad/s) and η₀ must cover the true values in 90–98 % of 200 data sets
(benchmarks/calibration_coverage.py; checked here on 60). No Taichi."""

import json

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.fit_arms import fit_maxwell
from tibpm.analysis.uncertainty import parameter_covariance, prediction_bands
from tibpm.cli.calibrate import main as calibrate

M1 = ve.MATERIAL_1
OMEGA = np.geomspace(0.6, 632.4, 16)         # the source's range, 5 points a decade
MU10 = float(ve.dynamic_viscosity("maxwell", M1, 10.0))
ETA0 = ve.zero_shear_viscosity("maxwell", M1)


def _noisy(rng, noise=0.02):
    gp, gpp = ve.moduli("maxwell", M1, OMEGA)
    return (gp * (1 + noise * rng.standard_normal(OMEGA.size)),
            gpp * (1 + noise * rng.standard_normal(OMEGA.size)))


def test_95_percent_intervals_cover_mu10_and_eta0_at_their_rate():
    """60 sets here (the 200 of the requirement: benchmarks/calibration_coverage.py, 97 % and
    95 %, results/calibration.md). Measured on these 60: coverage 98.3 % (μ′(10)), 96.7 % (η₀);
    RMS of z = ln(q̂/q)/sd (sd the interval's half-width in log over t) 0.80 and 0.92.
    Planted σ² = 1 (the noise not estimated from the residuals): z RMS ≈ 0.02, and σ² / 4:
    z RMS doubles; both fail."""
    rng = np.random.default_rng(2024)
    hits, z, n = np.zeros(2), [], 60
    for _ in range(n):
        gp, gpp = _noisy(rng)
        fit = fit_maxwell(OMEGA, gp, gpp, arms=4, n_starts=0)
        cov = parameter_covariance("maxwell", fit.params, OMEGA, gp, gpp)
        b = prediction_bands(cov, OMEGA)
        row = []
        for j, (key, truth) in enumerate((("mu_10", MU10), ("zero_shear_viscosity", ETA0))):
            v, lo, hi = b[key]["value"], b[key]["low"], b[key]["high"]
            hits[j] += lo <= truth <= hi
            row.append(np.log(v / truth) / (np.log(hi / lo) / 2 / cov.t_factor))
        z.append(row)
    rate, zrms = hits / n, np.sqrt(np.mean(np.square(z), axis=0))
    assert np.all((rate >= 0.88) & (rate <= 1.0)), rate
    assert np.all((zrms > 0.65) & (zrms < 1.35)), zrms


def test_noise_estimate_and_band_shapes():
    gp, gpp = _noisy(np.random.default_rng(5))
    fit = fit_maxwell(OMEGA, gp, gpp, arms=4, n_starts=0)
    cov = parameter_covariance("maxwell", fit.params, OMEGA, gp, gpp)
    assert cov.dof == 2 * OMEGA.size - 9 and 0.01 < cov.sigma < 0.03   # the 2 % put in
    b = prediction_bands(cov, OMEGA)
    for key in ("storage", "loss", "dynamic_viscosity"):
        lo, v, hi = (np.array(b[key][s]) for s in ("low", "value", "high"))
        assert lo.shape == OMEGA.shape and np.all(lo < v) and np.all(v < hi)


def test_exact_data_give_vanishing_intervals():
    gp, gpp = ve.moduli("maxwell", M1, OMEGA)
    cov = parameter_covariance("maxwell", M1, OMEGA, gp, gpp)
    v, lo, hi = cov.interval(lambda p: ve.zero_shear_viscosity("maxwell", p))
    assert hi / lo - 1 < 1e-6 and lo <= ETA0 <= hi


def test_calibrate_prints_and_writes_the_intervals(tmp_path, capsys):
    gp, gpp = _noisy(np.random.default_rng(7))
    data = tmp_path / "m1.csv"
    np.savetxt(data, np.c_[OMEGA, gp, gpp], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    assert calibrate([str(data), "--law", "maxwell", "--arms", "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    u = d["uncertainty"]
    assert u["level"] == 0.95 and "Jacobian" in u["method"]
    assert u["mu_10"]["low"] < u["mu_10"]["value"] < u["mu_10"]["high"]  # bound: an ordering
    assert set(u["parameters"]) == {"k[0]", "k[1]", "k[2]", "k[3]", "mu[0]", "mu[1]", "mu[2]",
                                    "mu[3]", "k_e"}
    assert calibrate([str(data), "--law", "maxwell", "--arms", "4"]) == 0
    assert "95 % intervals (Jacobian covariance): eta0" in capsys.readouterr().out
