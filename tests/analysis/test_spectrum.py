"""Regularised relaxation spectrum H(τ) (Tikhonov, λ by GCV) and the arm count by an
information criterion, on data made from known spectra. No Taichi."""

import json

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.fit_common import CalibrationError
from tibpm.analysis.spectrum import arm_count_criterion, relaxation_spectrum
from tibpm.cli.calibrate import main as calibrate

M1 = ve.MATERIAL_1
OMEGA_SOURCE = np.geomspace(0.6, 632.4, 16)          # the source's range, 5 points a decade
TAU_M1 = np.array(M1["mu"]) / np.array(M1["k"])


def _bimodal(omega, centres=(1e-2, 3.0), heights=(1e4, 3e3), width=0.5):
    """G′, G″ [Pa] of a continuous spectrum of two log-normal peaks (width in ln τ), by a
    fine quadrature (4000 points over 12 decades)."""
    lt = np.linspace(np.log(1e-7), np.log(1e5), 4000)
    h = sum(a * np.exp(-0.5 * ((lt - np.log(c)) / width) ** 2) for c, a in zip(centres, heights))
    x = omega[:, None] * np.exp(lt)[None, :]
    dl = lt[1] - lt[0]
    return (x * x / (1 + x * x)) @ h * dl, (x / (1 + x * x)) @ h * dl


def test_bimodal_continuous_spectrum_peaks_within_10_percent_in_tau():
    """Measured: peaks at 0.0100 and 3.000 s noise-free, within 1 % with 2 % noise. Planted
    fault (the G″ kernel times τ) leaves one peak, at 0.006 s: fails."""
    w = np.geomspace(0.01, 1e4, 31)
    gp, gpp = _bimodal(w)
    rng = np.random.default_rng(3)
    for noise in (0.0, 0.02):
        a = gp * (1 + noise * rng.standard_normal(w.size))
        b = gpp * (1 + noise * rng.standard_normal(w.size))
        s = relaxation_spectrum(w, a, b)
        assert len(s.peaks) == 2, s.peaks
        np.testing.assert_allclose(s.peaks, [1e-2, 3.0], rtol=0.10)
        assert s.rmsd_pct < 3 * 100 * noise + 0.1


def test_discrete_spectrum_peaks_at_its_relaxation_times_within_a_factor_1_1():
    """Material 1 at the source's frequencies: H peaks at its three arms inside the data
    (measured 0.0082, 0.091, 1.27 s against 0.0078, 0.092, 1.21 s), and a two-arm law's
    peaks (measured 0.0100, 10.55 s against 0.01, 10 s)."""
    gp, gpp = ve.moduli("maxwell", M1, OMEGA_SOURCE)
    s = relaxation_spectrum(OMEGA_SOURCE, gp, gpp)
    inside = np.sort(TAU_M1[(TAU_M1 > 1 / OMEGA_SOURCE.max()) & (TAU_M1 < 1 / OMEGA_SOURCE.min())
                            ])
    assert len(s.peaks) == inside.size
    assert np.all(np.abs(np.log(np.array(s.peaks) / inside)) < np.log(1.1)), s.peaks
    two = {"k": [1e4, 2e3], "mu": [1e2, 2e4], "k_e": 0.0}
    w = np.geomspace(1e-3, 1e4, 36)
    s = relaxation_spectrum(w, *ve.moduli("maxwell", two, w))
    assert np.all(np.abs(np.log(np.array(s.peaks) / [1e-2, 10.0])) < np.log(1.1)), s.peaks


def test_spectrum_refuses_bad_options_by_name():
    gp, gpp = ve.moduli("maxwell", M1, OMEGA_SOURCE)
    with pytest.raises(CalibrationError, match="tau range"):
        relaxation_spectrum(OMEGA_SOURCE, gp, gpp, tau_range=(1.0, 0.1))
    with pytest.raises(CalibrationError, match="lambdas"):
        relaxation_spectrum(OMEGA_SOURCE, gp, gpp, lambdas=[-1.0])


def test_bic_picks_four_arms_for_material_1_and_recovers_it():
    """Noise-free: BIC picks 4 (the RMSD falls from 8 % at 3 arms to 1e-14 % at 4; 5 and more
    come out with the extra arms at k = 0), and the 4-arm fit gives μ′(10) and Σμ within
    0.5 %. With 2 % noise (5 sets) BIC picks 4 arms in every set, never more: the fifth arm
    lowers the RSS by less than its ln n penalty. Planted fault (penalty 0) picks 5+."""
    gp, gpp = ve.moduli("maxwell", M1, OMEGA_SOURCE)
    r = arm_count_criterion(OMEGA_SOURCE, gp, gpp)
    assert r["recommended"] == 4
    fit = r["fits"][4]
    mu10 = float(ve.dynamic_viscosity("maxwell", M1, 10.0))
    # the issue asks 0.5 %; exact data are fitted back to round-off (measured 4.4e-16)
    assert abs(float(fit.dynamic_viscosity(10.0)) / mu10 - 1) < 1e-12
    assert abs(fit.zero_shear_viscosity / ve.zero_shear_viscosity("maxwell", M1) - 1) < 1e-12
    rng = np.random.default_rng(7)
    for _ in range(5):
        a = gp * (1 + 0.02 * rng.standard_normal(gp.size))
        b = gpp * (1 + 0.02 * rng.standard_normal(gp.size))
        assert arm_count_criterion(OMEGA_SOURCE, a, b, n_starts=2)["recommended"] == 4


def test_calibrate_spectrum_prints_writes_json_and_plot(tmp_path, capsys):
    gp, gpp = ve.moduli("maxwell", M1, OMEGA_SOURCE)
    data = tmp_path / "m1.csv"
    np.savetxt(data, np.c_[OMEGA_SOURCE, gp, gpp], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    spec, png = tmp_path / "spec.json", tmp_path / "fit.png"
    assert calibrate([str(data), "--law", "maxwell", "--arms", "4", "--spectrum", str(spec),
                      "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "recommended: 4 arm(s)" in out and "spectrum" in out
    d = json.loads(spec.read_text())
    assert len(d["tau_s"]) == len(d["H_Pa"]) and d["rule"] == "gcv"
    assert d["arm_count"]["recommended"] == 4
    assert (tmp_path / "fit_spectrum.png").stat().st_size > 1000
