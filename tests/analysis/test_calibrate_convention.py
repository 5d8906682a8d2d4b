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


@pytest.mark.parametrize("extra", [[], ["--factor", "none"], ["--arms", "4", "--beta", "0.7"]])
def test_one_relaxation_file_through_both_commands_writes_the_same_bond_law(tmp_path, capsys,
                                                                            extra):
    """``tibpm calibrate`` recognises the time-domain columns and fits as calibrate-time does.
    Planted: calibrate's time path without the factor options (beta = 1 written by
    calibrate): fails on the factor 2 (bulk) and 1/0.7; planted --arms dropped: the third
    case fails on 4 arms against auto's."""
    relax = _relaxation_file(tmp_path / "relax.csv")
    out_c, out_t = tmp_path / "c.toml", tmp_path / "t.toml"
    assert calibrate([relax, "--out", str(out_c), *extra]) == 0
    assert calibrate([relax, "--law", "maxwell", "--out", str(tmp_path / "c2.toml"),
                      *extra]) == 0
    assert calibrate_time([relax, "--out", str(out_t), *extra]) == 0
    capsys.readouterr()
    law_c, bond_c, meta_c = read_param_file(out_c)
    law_t, bond_t, meta_t = read_param_file(out_t)
    assert law_c == law_t == "maxwell" and meta_c["beta"] == meta_t["beta"]
    assert meta_c["convention"] == meta_t["convention"] == CONVENTION
    assert bond_c == bond_t == read_param_file(tmp_path / "c2.toml")[1]


def test_calibrate_refuses_what_time_domain_data_cannot_take(tmp_path, capsys):
    relax = _relaxation_file(tmp_path / "relax.csv")
    assert calibrate([relax, "--law", "burgers"]) == 2
    assert "fitted by generalized Maxwell arms: --law maxwell" in capsys.readouterr().err
    assert calibrate([relax, "--omega-min", "1"]) == 2
    err = capsys.readouterr().err
    assert "--omega-min applies to oscillatory data" in err and "Traceback" not in err
    assert calibrate([_sweep_file(tmp_path / "s.csv")]) == 2
    assert "--law is required for oscillatory data" in capsys.readouterr().err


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


def test_calibrate_time_warns_when_the_law_does_not_describe_the_data(tmp_path, capsys):
    """A G(t) that rises and falls (no generalized Maxwell law does): RMSD 43 % (measured),
    warned as above 10 %; material 1's exact G(t) is not warned about."""
    t = np.geomspace(1e-4, 1e2, 40)
    wavy = _relaxation_file(tmp_path / "wavy.csv", t, 1e4 * (1.0 + 0.6 * np.sin(2 * np.log(t))))
    assert calibrate_time([wavy]) == 0
    err = capsys.readouterr().err
    assert "% is above 10 %: the generalized Maxwell law does not describe these data" in err
    assert calibrate_time([_relaxation_file(tmp_path / "m1.csv")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_calibrate_help_lists_the_batch_options(capsys):
    assert calibrate(["--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--workers", "--scheduler", "--out-dir", "--retries", "--timeout"):
        assert option in out


def test_a_repeated_batch_names_the_files_it_did_not_fit_again(tmp_path, capsys,
                                                               monkeypatch):
    """The batch's second run finds both parameter files there: it says so, naming the files
    (the cluster replaced by the outcome a rerun has: every task skipped)."""
    import contextlib

    from tibpm.cli import calibrate_batch
    from tibpm.study.cluster import Outcome

    files = [_sweep_file(tmp_path / "a.csv"), _sweep_file(tmp_path / "b.csv")]
    monkeypatch.setattr(calibrate_batch, "connect", lambda *a, **k: contextlib.nullcontext(None))
    monkeypatch.setattr(calibrate_batch, "run_batch",
                        lambda *a, **k: (Outcome(skipped=["a", "b"]), [], tmp_path / "t.csv"))
    out = tmp_path / "cal"
    from tibpm.cli.main import main

    assert main(["calibrate", *files, "--law", "maxwell", "--out-dir", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"2 of 2 file(s) not fitted again, their parameter files in {out.resolve()}" in err
    assert f"{files[0]}, {files[1]}" in err


def test_data_at_one_frequency_are_warned_about(tmp_path, capsys):
    w = np.full(5, 10.0)
    gp, gpp = ve.moduli("maxwell", M1, w)
    path = tmp_path / "one_w.csv"
    np.savetxt(path, np.c_[w, gp, gpp], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    calibrate([str(path), "--law", "kelvin_voigt"])
    assert "all 5 points are at one frequency" in capsys.readouterr().err
