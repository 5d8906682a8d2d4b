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


def _one_file(path, sweeps, layout):
    """The sweeps in one file: 'column' (a temperature column in °C, rows of all sweeps
    interleaved by ω, the temperature read with ±0.2 K jitter) or 'blocks' (TRIOS-like
    [step] sections, one per temperature, no temperature column)."""
    rng = np.random.default_rng(1)
    if layout == "column":
        rows = np.vstack([np.c_[np.full(w.size, t - 273.15) + rng.uniform(-0.2, 0.2, w.size),
                                w, gp, gpp] for t, w, gp, gpp in sweeps])
        rows = rows[np.argsort(rows[:, 1], kind="stable")]
        np.savetxt(path, rows, delimiter=",", comments="",
                   header="Temperature [°C],omega [rad/s],G' [Pa],G'' [Pa]")
        return str(path)
    lines = ["Filename\tmaster.tri", ""]
    for i, (t, w, gp, gpp) in enumerate(sweeps):
        lines += ["[step]", f"Frequency sweep ({t - 273.15:g} °C) - {i + 1}",
                  "Angular frequency\tStorage modulus\tLoss modulus", "rad/s\tPa\tPa"]
        lines += [f"{a:.17g}\t{b:.17g}\t{c:.17g}" for a, b, c in zip(w, gp, gpp)]
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    return str(path)


def test_reader_takes_a_temperature_column_in_kelvin(tmp_path):
    from tibpm.analysis.rheodata import read_rheo

    sweeps = _sweeps(np.zeros(4), noise=0.0)
    data = read_rheo(_one_file(tmp_path / "t.csv", sweeps, "column"))
    assert data.temperature is not None and data.temperature.shape == data.omega.shape
    assert np.all(np.abs(data.temperature[:, None] - TEMPS[None, :]).min(axis=1) < 0.21)
    path = tmp_path / "k.csv"
    np.savetxt(path, np.c_[np.full(3, 400.0), OMEGA[:3], np.ones(3), np.ones(3)],
               delimiter=",", header="temp,omega,G',G''", comments="")
    assert read_rheo(path, temperature_unit="K").temperature.tolist() == [400.0] * 3
    assert read_rheo(path).temperature.tolist() == [673.15] * 3      # default °C
    assert read_rheo(_one_file(tmp_path / "b.txt", sweeps, "blocks")).temperature is None


@pytest.mark.parametrize("layout", ["column", "blocks"])
def test_one_file_master_curve_recovers_the_wlf_shifts(tmp_path, capsys, layout):
    """The same sweeps as one file: a temperature column (rows grouped by temperature, the
    sweep within 0.5 K of --t-ref taken as T_ref) or one TRIOS block per temperature with
    --temperatures. Planted: rows grouped by exact temperature (each jittered reading its own
    sweep): the column case fails. (A 0.1 K gap is not caught: 16 readings within ±0.2 K
    leave no gap that wide.)"""
    from tibpm.cli.main import main as tibpm

    true = wlf_log10_shift(TEMPS, T_REF, 8.86, 101.6)
    path = _one_file(tmp_path / ("m.csv" if layout == "column" else "m.txt"), _sweeps(true),
                     layout)
    extra = [] if layout == "column" else ["--temperatures", "140,150,160,170"]
    rc = tibpm(["calibrate", path, "--law", "maxwell", "--arms", "4", "--shift", "wlf",
                "--t-ref", "150", "--json", *extra])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    d = json.loads(cap.out)
    assert len(d["shift"]["temperatures_K"]) == 4
    np.testing.assert_allclose(10 ** (np.array(d["shift"]["log10_a"]) - true), 1, atol=0.03)
    assert d["uncertainty"]["mu_10"]["value"] == pytest.approx(MU10, rel=0.02)
    assert d["zero_shear_viscosity"] == pytest.approx(ETA0, rel=0.02)


def test_one_file_master_curve_input_errors(tmp_path, capsys):
    from tibpm.cli.main import main as tibpm

    sweeps = _sweeps(np.zeros(4))
    col = _one_file(tmp_path / "m.csv", sweeps, "column")
    assert tibpm(["calibrate", col, "--law", "maxwell", "--shift", "free", "--t-ref", "150",
                  "--temperatures", "140,150,160,170"]) == 2
    assert "has a temperature column" in capsys.readouterr().err
    blocks = _one_file(tmp_path / "m.txt", sweeps, "blocks")
    assert tibpm(["calibrate", blocks, "--law", "maxwell", "--shift", "free", "--t-ref", "150",
                  "--temperatures", "140,150"]) == 2
    assert "2 value(s) for 4 block(s)" in capsys.readouterr().err
    single = tmp_path / "one.csv"
    np.savetxt(single, np.c_[OMEGA, sweeps[0][2], sweeps[0][3]], delimiter=",", comments="",
               header="omega [rad/s],G' [Pa],G'' [Pa]")
    assert tibpm(["calibrate", str(single), "--law", "maxwell", "--shift", "free",
                  "--t-ref", "150"]) == 2
    assert "one sweep (no temperature column, one block)" in capsys.readouterr().err
