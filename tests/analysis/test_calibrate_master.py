"""Master curves: material 1's sweeps at four temperatures shifted by a known WLF (C₁ = 8.86,
C₂ = 101.6 K, T_ref = 423.15 K) with 2 % noise; the shifts fitted back, the law refitted to the
master curve. No Taichi."""

import json

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.fit_common import CalibrationError
from tibpm.analysis.frequency_fit import fit_data
from tibpm.analysis.shift import arrhenius_log10_shift, shift_to_master, wlf_log10_shift
from tibpm.cli.calibrate import main as calibrate

M1 = ve.MATERIAL_1
T_REF = 423.15
TEMPS = T_REF + np.array([-10.0, 0.0, 10.0, 20.0])
OMEGA = np.geomspace(0.6, 632.4, 16)
MU10 = float(ve.dynamic_viscosity("maxwell", M1, 10.0))
ETA0 = ve.zero_shear_viscosity("maxwell", M1)


def _sweeps(log10_a, noise=0.02, seed=3):
    rng = np.random.default_rng(seed)
    out = []
    for temp, la in zip(TEMPS, log10_a):
        gp, gpp = ve.moduli("maxwell", M1, OMEGA * 10 ** la)
        out.append((temp, OMEGA, gp * (1 + noise * rng.standard_normal(OMEGA.size)),
                    gpp * (1 + noise * rng.standard_normal(OMEGA.size))))
    return out


@pytest.mark.parametrize("model", ["free", "wlf"])
def test_wlf_shifts_recovered_and_master_curve_refits_material_1(model):
    """Measured (seed 3): a_T within 1.8 % (free) and 1.5 % (wlf), 1σ 0.7-1.9 %; the master
    curve's μ′(10) within 0.2 % and Σμ within 0.4 %. Planted: the log-grid of the master's
    relaxation times one a decade: a_T off by up to 6 %, fails."""
    true = wlf_log10_shift(TEMPS, T_REF, 8.86, 101.6)
    res = shift_to_master(_sweeps(true), T_REF, model=model)
    err = 10 ** (res.log10_a - true) - 1
    assert np.all(np.abs(err) < 0.03), err
    assert np.all(np.abs(res.log10_a - true) < 3 * res.log10_a_sd + 1e-12)
    # the noise put in: measured 0.44 % off it at seed 3
    # bound: 5 %, a seed's rms of 2n samples scatters ~1/√(2n) ≈ 5 % about the noise level
    assert res.rms_log == pytest.approx(0.02, rel=0.05)
    fit = fit_data("maxwell", res.omega, res.storage, res.loss, arms=4, n_starts=0)
    assert float(fit.dynamic_viscosity(10.0)) == pytest.approx(MU10, rel=0.02)
    assert fit.zero_shear_viscosity == pytest.approx(ETA0, rel=0.02)
    if model == "wlf":
        assert res.model_params["C1"] == pytest.approx(8.86, rel=0.1)
        assert res.model_params["C2 [K]"] == pytest.approx(101.6, rel=0.1)


def test_arrhenius_and_vertical_shift_recovered():
    true = arrhenius_log10_shift(TEMPS, T_REF, 1.2e5)
    sweeps = _sweeps(true, noise=0.0)
    b = np.array([1.05, 1.0, 0.97, 0.93])
    sweeps = [(t, w, gp * bi, gpp * bi) for (t, w, gp, gpp), bi in zip(sweeps, b)]
    res = shift_to_master(sweeps, T_REF, model="arrhenius", vertical=True)
    assert res.model_params["E_a [J/mol]"] == pytest.approx(1.2e5, rel=1e-3)
    np.testing.assert_allclose(10 ** res.log10_b, b, rtol=3e-4)    # measured 1.0e-4


def test_bad_shift_input_is_refused():
    sweeps = _sweeps(np.zeros(4))
    with pytest.raises(CalibrationError, match="reference temperature 400 K is not one of"):
        shift_to_master(sweeps, 400.0, model="free")
    with pytest.raises(CalibrationError, match="shift model 'vft'"):
        shift_to_master(sweeps, T_REF, model="vft")
    with pytest.raises(CalibrationError, match="1 temperature"):
        shift_to_master(sweeps[:1], T_REF)


def test_calibrate_shift_cli_writes_shifts_and_the_master_fit(tmp_path, capsys):
    true = wlf_log10_shift(TEMPS, T_REF, 8.86, 101.6)
    files = []
    for i, (temp, w, gp, gpp) in enumerate(_sweeps(true)):
        path = tmp_path / f"sweep_{i}.csv"
        np.savetxt(path, np.c_[w, gp, gpp], delimiter=",",
                   header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
        files.append(str(path))
    celsius = ",".join(f"{t - 273.15:g}" for t in TEMPS)
    out = tmp_path / "master.toml"
    from tibpm.cli.main import main as tibpm
    rc = tibpm(["calibrate", *files, "--law", "maxwell", "--arms", "4", "--shift", "wlf",
                "--temperatures", celsius, "--t-ref", "150", "--out", str(out), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    d = json.loads(cap.out)
    np.testing.assert_allclose(d["shift"]["log10_a"], true, atol=0.013)   # a_T within 3 %
    assert d["uncertainty"]["mu_10"]["value"] == pytest.approx(MU10, rel=0.02)
    from tibpm.io.paramfile import read_param_file
    _, _, meta = read_param_file(out)
    assert meta["shift"]["model"] == "wlf" and len(meta["shift"]["log10_a_sd"]) == 4
    rc = tibpm(["calibrate", *files, "--law", "maxwell", "--shift", "free",
                "--temperatures", "140,150", "--t-ref", "150"])
    assert rc == 2 and "2 value(s) for 4 file(s)" in capsys.readouterr().err
