"""One convention for both calibration commands, and the checks before the fit.

``tibpm calibrate`` (oscillatory) and ``tibpm calibrate-time`` (relaxation, creep) write the
bond law = material shear law / β with β the bulk factor by default; material 1's relaxation
modulus and its G′, G″ (both exact, from the law) must give the same bond law. No Taichi."""

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.cli.calibrate import CONVENTION
from tibpm.cli.calibrate import main as calibrate
from tibpm.cli.calibrate_time import main as calibrate_time
from tibpm.io.paramfile import read_param_file

M1 = ve.MATERIAL_1
BULK_BETA = 0.5          # the packaged rheometer's packing made periodic: C44 per unit modulus


def _relaxation_file(path, t=None, g=None):
    t = np.geomspace(1e-6, 1e2, 40) if t is None else t
    g = ve.relaxation_modulus("maxwell", M1, t) if g is None else g
    np.savetxt(path, np.c_[t, g], delimiter=",", header="time [s],G(t) [Pa]", comments="")
    return str(path)


def _sweep_file(path, n=20):
    w = np.geomspace(0.6, 632.4, n)
    gp, gpp = ve.moduli("maxwell", M1, w)
    np.savetxt(path, np.c_[w, gp, gpp], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    return str(path)


def test_both_commands_write_the_same_bond_law_by_the_bulk_factor(tmp_path, capsys):
    """Fails when the two commands part: planted ``beta = 1.0`` as calibrate-time's default
    (the old convention), this test failed on the factor 2 between the two files."""
    relax, sweep = _relaxation_file(tmp_path / "relax.csv"), _sweep_file(tmp_path / "sweep.csv")
    out_t, out_f = tmp_path / "time.toml", tmp_path / "freq.toml"
    assert calibrate_time([relax, "--out", str(out_t)]) == 0
    assert calibrate([sweep, "--law", "maxwell", "--arms", "4", "--out", str(out_f)]) == 0
    capsys.readouterr()
    law_t, bond_t, meta_t = read_param_file(out_t)
    law_f, bond_f, meta_f = read_param_file(out_f)
    assert law_t == law_f == "maxwell"
    for meta in (meta_t, meta_f):
        assert meta["beta"] == pytest.approx(BULK_BETA, rel=1e-9)
        assert meta["convention"] == CONVENTION and meta["beta_kind"].startswith("bulk")
    # each is material 1 / β (the exact law fitted back: measured ≤ 4.6e-15, the time fit's
    # round-off; bounds 1e-9)
    for bond in (bond_t, bond_f):
        np.testing.assert_allclose(sorted(bond["k"]), sorted(np.array(M1["k"]) / BULK_BETA),
                                   rtol=1e-9)
        np.testing.assert_allclose(sorted(bond["mu"]), sorted(np.array(M1["mu"]) / BULK_BETA),
                                   rtol=1e-9)
        assert bond["k_e"] == pytest.approx(M1["k_e"] / BULK_BETA, rel=1e-9)


def test_calibrate_refuses_a_time_domain_file_and_points_to_calibrate_time(tmp_path, capsys):
    relax = _relaxation_file(tmp_path / "relax.csv")
    assert calibrate([relax, "--law", "maxwell"]) == 2
    err = capsys.readouterr().err
    assert "time-domain data (relaxation, 40 rows)" in err
    assert f"tibpm calibrate-time {relax}" in err and "Traceback" not in err


@pytest.mark.parametrize("command", ["calibrate", "calibrate-time"])
def test_an_unwritable_out_is_refused_before_the_fit(tmp_path, capsys, monkeypatch, command):
    """Planted: the check moved after the fit, the monkeypatched fit was reached and failed."""
    import tibpm.analysis.time_domain as td
    import tibpm.cli.calibrate as cal

    def boom(*a, **k):
        raise AssertionError("the fit ran before --out was checked")

    monkeypatch.setattr(cal, "fit_data", boom)
    monkeypatch.setattr(td, "fit_time_data", boom)
    out = str(tmp_path / "nodir" / "sub" / "p.toml")
    if command == "calibrate":
        rc = calibrate([_sweep_file(tmp_path / "s.csv"), "--law", "maxwell", "--out", out])
    else:
        rc = calibrate_time([_relaxation_file(tmp_path / "r.csv"), "--out", out])
    err = capsys.readouterr().err
    assert rc == 2 and f"--out {out}: folder" in err and "does not exist" in err


def test_calibrate_time_one_row_is_refused_cleanly(tmp_path, capsys):
    t = np.array([1e-3])
    one = _relaxation_file(tmp_path / "one.csv", t, ve.relaxation_modulus("maxwell", M1, t))
    assert calibrate_time([one]) == 2
    err = capsys.readouterr().err
    assert "1 data point(s) are fewer than the 3 parameters" in err and one in err
    assert "TypeError" not in err


def test_calibrate_time_warns_about_unordered_and_repeated_times(tmp_path, capsys):
    t = np.geomspace(1e-6, 1e2, 40)
    g = ve.relaxation_modulus("maxwell", M1, t)
    t[[3, 4]], g[[3, 4]] = t[[4, 3]], g[[4, 3]]   # lines 5 and 6 swapped
    t[10], g[10] = t[9], g[9]                     # line 12 repeats line 11
    bad = _relaxation_file(tmp_path / "bad.csv", t, g)
    assert calibrate_time([bad]) == 0
    err = capsys.readouterr().err
    assert "times do not increase down the file (line(s) 5)" in err
    assert "repeated times at lines 11 and 12" in err


def test_calibrate_help_lists_the_batch_options(capsys):
    assert calibrate(["--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--workers", "--scheduler", "--out-dir", "--retries", "--timeout"):
        assert option in out


def test_data_at_one_frequency_are_warned_about(tmp_path, capsys):
    w = np.full(5, 10.0)
    gp, gpp = ve.moduli("maxwell", M1, w)
    path = tmp_path / "one_w.csv"
    np.savetxt(path, np.c_[w, gp, gpp], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    calibrate([str(path), "--law", "kelvin_voigt"])
    assert "all 5 points are at one frequency" in capsys.readouterr().err
