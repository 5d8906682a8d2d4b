"""Calibration: fits, sub-ranges, noise, errors, CLI, data readers, parameter files.

Pure numpy/scipy; no Taichi.
"""

import json
import math
import time
import warnings

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.fit_arms import fit_burgers, fit_maxwell
from tibpm.analysis.fit_common import CalibrationError, residuals, rmsd_pct
from tibpm.analysis.frequency_fit import fit_ranges, parse_ranges, split_ranges
from tibpm.cli.calibrate import main
from tibpm.laws.scaling import scale_params
from tibpm.analysis.rheodata import RheoDataError, read_micro_macro_factor, read_rheo
from tibpm.io.paramfile import ParamFileError, read_param_file, read_params, write_params

M1 = ve.MATERIAL_1
SEED_RANGES = [(s["omega_min"], s["omega_max"]) for s in ve.BURGERS_SETS]


def material1(n=20, lo=0.6, hi=632.4):
    w = np.geomspace(lo, hi, n)
    gp, gpp = ve.moduli("maxwell", M1, w)
    return w, gp, gpp


def noisy(gp, gpp, seed, level=0.02):
    rng = np.random.default_rng(seed)
    return (gp * (1 + level * rng.standard_normal(gp.size)),
            gpp * (1 + level * rng.standard_normal(gpp.size)))


def write_table(path, w, gp, gpp, header="omega [rad/s], G' [Pa], G'' [Pa]"):
    with open(path, "w") as fh:
        fh.write(header + "\n")
        for a, b, c in zip(w, gp, gpp):
            fh.write(f"{float(a)!r}, {float(b)!r}, {float(c)!r}\n")
    return str(path)


# --------------------------------------------------------------------------- maxwell


def test_material1_four_arms():
    w, gp, gpp = material1(20)
    res = fit_maxwell(w, gp, gpp, arms=4)
    # the law's own curve fitted back: measured 1.8e-14 % and 4e-16 of Σμ (bounds 1e-9)
    assert res.rmsd_pct <= 1e-9
    assert res.rmsd_storage_pct <= 1e-9 and res.rmsd_loss_pct <= 1e-9
    assert float(res.dynamic_viscosity(10.0)) == pytest.approx(399.0, abs=1.0)
    assert sum(res.params["mu"]) == pytest.approx(sum(M1["mu"]), rel=1e-9)
    assert res.zero_shear_viscosity == pytest.approx(sum(M1["mu"]), rel=1e-9)
    assert res["params"] is res.params  # also usable as a mapping
    # the tau = 1.6e-5 s arm lies below 1/omega_max = 1.6e-3 s: flagged, mu still right
    taus = [mu / k for k, mu in zip(res.params["k"], res.params["mu"])]
    i = int(np.argmin(taus))
    assert "tau_below_data" in res.arm_flags[i]
    assert res.params["mu"][i] == pytest.approx(63.1, rel=1e-9)     # measured 3e-16
    for fl, t in zip(res.arm_flags, taus):
        if 1 / w.max() <= t <= 1 / w.min():
            assert "tau_below_data" not in fl and "tau_above_data" not in fl
    # the derived viscosity at the data's omega
    np.testing.assert_allclose(res.dynamic_viscosity(), ve.dynamic_viscosity("maxwell", M1, w),
                               rtol=1e-9)                       # measured 4e-16


def test_auto_arms_chooses_four_on_material1():
    w, gp, gpp = material1(20)
    res = fit_maxwell(w, gp, gpp, arms="auto")
    assert res.arms == 4
    assert [row["arms"] for row in res.auto] == [1, 2, 3, 4, 5]
    assert res.auto[2]["rmsd_pct"] > 1.0 > 0.1 > res.auto[3]["rmsd_pct"]


def test_fewer_arms_do_worse_and_fit_is_global():
    # three arms cannot fit material 1; many more random starts do not find a better 3-arm fit
    w, gp, gpp = material1(20)
    r3 = fit_maxwell(w, gp, gpp, arms=3)
    r3_many = fit_maxwell(w, gp, gpp, arms=3, n_starts=60, seed=7)
    assert r3.rmsd_pct > 1.0
    assert r3.cost <= r3_many.cost * (1 + 1e-6)


def test_global_stage_spectrum_start_finds_the_relaxation_times():
    # the dense-grid NNLS spectrum that seeds the local fits already sits near material 1's
    # three in-range relaxation times (the fourth, 1.6e-5 s, is a dashpot over the data)
    from tibpm.analysis import fit_arms as cal

    w, gp, gpp = material1(20)
    proj = cal._Projection(w, gp, gpp, True)
    lo, hi, _, _ = cal._bounds(w)
    start = np.exp(cal._spectrum_start(proj, 4, lo, hi))
    true = np.sort(np.array(M1["mu"]) / np.array(M1["k"]))
    for t in true[1:]:
        # bound: a starting guess within a factor 2 of each τ (a heuristic), not an accuracy
        assert np.min(np.abs(np.log(start / t))) < math.log(2.0), (start, t)


def test_noise_robustness_ten_seeds():
    w, gp, gpp = material1(20)
    values = []
    for seed in range(10):
        a, b = noisy(gp, gpp, seed)
        res = fit_maxwell(w, a, b, arms=4)
        values.append(float(res.dynamic_viscosity(10.0)))
        # 2 % noise: the RMSD is of the order of the noise
        assert res.rmsd_pct < 3.0
    assert np.all(np.abs(np.array(values) / 399.0 - 1) <= 0.03), values


def test_k_e_can_be_exactly_zero():
    # a single Maxwell fluid whose G' is lowered by 10 % below its crossover: the best k_e
    # would be negative, so NNLS returns exactly 0
    w = np.geomspace(0.1, 100, 30)
    p = {"k": [1e4], "mu": [1e3], "k_e": 0.0}
    gp, gpp = ve.moduli("maxwell", p, w)
    gp = np.where(w < 10, 0.9 * gp, gp)
    res = fit_maxwell(w, gp, gpp, arms=1)
    assert res.params["k_e"] == 0.0
    assert any("k_e = 0" in f for f in res.flags)
    assert fit_maxwell(w, gp, gpp, arms=1, fit_k_e=False).params["k_e"] == 0.0


def test_standard_errors_shrink_with_data():
    w, gp, gpp = material1(20)
    a, b = noisy(gp, gpp, 3)
    res = fit_maxwell(w, a, b, arms=4)
    assert set(res.standard_errors) == {"k", "mu", "k_e"}
    assert len(res.standard_errors["mu"]) == 4
    i = int(np.argmax(np.array(res.params["mu"]) / np.array(res.params["k"])))  # slowest arm
    assert 0 < res.relative_errors["mu"][i] < 0.2
    # for the arm far below the data's time range k is undetermined, mu is
    j = int(np.argmin(np.array(res.params["mu"]) / np.array(res.params["k"])))
    assert res.relative_errors["mu"][j] < 0.1
    assert res.relative_errors["k"][j] > 1.0 or "tau_at_bound" in res.arm_flags[j]
    w2, gp2, gpp2 = material1(80)
    a2, b2 = noisy(gp2, gpp2, 3)
    res2 = fit_maxwell(w2, a2, b2, arms=4)
    assert res2.relative_errors["mu"][0] < res.relative_errors["mu"][i]


def test_four_arm_fit_of_50_points_is_fast():
    w, gp, gpp = material1(50)
    a, b = noisy(gp, gpp, 11)
    t0 = time.perf_counter()
    res = fit_maxwell(w, a, b, arms=4)
    elapsed = time.perf_counter() - t0
    print(f"4-arm fit of 50 points: {elapsed:.3f} s")
    assert elapsed < 5.0    # bound: a time limit on a shared machine, not an accuracy
    assert res.rmsd_pct < 3.0


# --------------------------------------------------------------------------- burgers


def test_burgers_recovers_its_own_parameters():
    for s in ve.BURGERS_SETS:
        w = np.geomspace(s["omega_min"] / 10, s["omega_max"] * 10, 25)
        gp, gpp = ve.moduli("burgers", s["params"], w)
        res = fit_burgers(w, gp, gpp)
        assert res.rmsd_pct < 1e-8
        for key, val in s["params"].items():     # measured ≤ 4e-13 (bounds 1e-9)
            assert res.params[key] == pytest.approx(val, rel=1e-9), key
        assert res.zero_shear_viscosity == pytest.approx(s["params"]["mu_m"], rel=1e-9)


def test_burgers_subranges_of_material1():
    """The seed's five ranges on material 1's curve. 20 points over the whole range leave only
    ~3 per sub-range (fewer than Burgers' 4 parameters), so this uses 200 log-spaced points
    (~32 per sub-range)."""
    w, gp, gpp = material1(200)
    full = fit_burgers(w, gp, gpp)
    subs = fit_ranges(w, gp, gpp, "burgers", SEED_RANGES)
    mu_m = [r.params["mu_m"] for r in subs]
    mu_k = [r.params["mu_k"] for r in subs]
    k_m = [r.params["k_m"] for r in subs]
    assert all(np.diff(mu_m) < 0), mu_m
    assert all(np.diff(mu_k) < 0), mu_k
    assert all(np.diff(k_m) > 0), k_m
    assert full.rmsd_pct > 10.0  # one Burgers set cannot fit the whole range
    for r in subs:
        assert r.n_points >= 25
        assert r.rmsd_pct < full.rmsd_pct
        assert r.rmsd_storage_pct < full.rmsd_storage_pct
        assert r.rmsd_loss_pct < full.rmsd_loss_pct
        assert r.rmsd_pct < 3.0
    # the seed fitted measured data, not this curve: still the same values within a factor 2
    for r, s in zip(subs, ve.BURGERS_SETS):
        for key, val in s["params"].items():
            assert 0.5 < r.params[key] / val < 2.0, (s["omega_min"], key, r.params[key], val)


def test_burgers_full_range_is_the_global_minimum():
    # a brute-force direct fit in log-parameters from many random starts finds no lower cost
    from scipy.optimize import least_squares

    w, gp, gpp = material1(20)
    res = fit_burgers(w, gp, gpp)
    keys = ("k_m", "mu_m", "k_k", "mu_k")
    rng = np.random.default_rng(0)
    best = np.inf
    with np.errstate(all="ignore"):
        for _ in range(40):
            q0 = rng.uniform(np.log([1e3, 1e1, 1e3, 1e0]), np.log([1e6, 1e6, 1e6, 1e4]))
            def f(q):
                par = dict(zip(keys, np.exp(np.clip(q, -60, 60))))
                return residuals("burgers", par, w, gp, gpp)

            sol = least_squares(f, q0, method="lm", max_nfev=3000)
            best = min(best, float(sol.fun @ sol.fun))
    assert res.cost <= best * (1 + 1e-6)


def test_split_and_parse_ranges():
    w, _, _ = material1(20)
    rs = split_ranges(w, 5)
    assert len(rs) == 5
    assert rs[0][0] == pytest.approx(0.6, rel=1e-12) and rs[-1][1] == pytest.approx(632.4, rel=1e-12)
    assert all(a[1] < b[0] for a, b in zip(rs, rs[1:]))
    assert parse_ranges("0.6-1.9, 2.7-8.1") == [(0.6, 1.9), (2.7, 8.1)]
    assert parse_ranges("1e-1-2e0,3:4") == [(0.1, 2.0), (3.0, 4.0)]
    with pytest.raises(CalibrationError, match="bad range"):
        parse_ranges("1.9-0.6")
    with pytest.raises(CalibrationError):
        parse_ranges("a-b")


def test_library_errors():
    w, gp, gpp = material1(8)
    with pytest.raises(CalibrationError, match="fewer than the 9 parameters"):
        fit_maxwell(w, gp, gpp, arms=4)
    with pytest.raises(CalibrationError, match="fewer than the 4 parameters"):
        fit_burgers(w[:3], gp[:3], gpp[:3])
    bad = gp.copy()
    bad[2] = -1.0
    with pytest.raises(CalibrationError, match=r"G'\[2\]"):
        fit_maxwell(w, bad, gpp, arms=1)
    with pytest.raises(CalibrationError, match="auto"):
        fit_maxwell(w, gp, gpp, arms="many")


def test_rmsd_definition():
    r = np.array([0.1, -0.1, 0.0, 0.2])
    s, l_, o = rmsd_pct(r)
    assert s == pytest.approx(10.0, rel=1e-12)
    assert l_ == pytest.approx(math.sqrt(0.02) * 100, rel=1e-12)
    assert o == pytest.approx(math.sqrt(0.06 / 4) * 100, rel=1e-12)


def test_scale_params():
    p = scale_params("maxwell", M1, 2.0)
    assert p["k"] == [k / 2 for k in M1["k"]] and p["k_e"] == M1["k_e"] / 2
    assert p["mu"] == [m / 2 for m in M1["mu"]]
    with pytest.raises(ValueError, match="beta must be a finite number > 0"):
        scale_params("maxwell", M1, 0.0)


# --------------------------------------------------------------------------- CLI


def test_cli_maxwell_json_out_plot_beta(tmp_path, capsys):
    w, gp, gpp = material1(20)
    data = write_table(tmp_path / "m1.csv", w, gp / 1e3, gpp / 1e3,
                       header="omega [rad/s], G' [kPa], G'' [kPa]")
    out, png = tmp_path / "bond.toml", tmp_path / "fit.png"
    rc = main([data, "--law", "maxwell", "--arms", "4", "--beta", "0.5", "--out", str(out),
               "--plot", str(png), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    d = json.loads(cap.out)
    for key in ("law", "params", "rmsd_storage_pct", "rmsd_loss_pct", "rmsd_pct",
                "dynamic_viscosity", "zero_shear_viscosity", "standard_errors", "flags"):
        assert key in d
    assert d["law"] == "maxwell" and d["rmsd_pct"] <= 1e-9     # measured 1.8e-14 %
    np.testing.assert_allclose(d["dynamic_viscosity"]["omega"], w, rtol=1e-12)
    i10 = int(np.argmin(abs(w - 10)))
    assert d["dynamic_viscosity"]["value"][i10] == pytest.approx(
        float(ve.dynamic_viscosity("maxwell", M1, w[i10])), rel=1e-9)     # measured 3e-16
    assert d["zero_shear_viscosity"] == pytest.approx(4256.2, rel=1e-9)     # measured 4e-16
    # the file holds the bond law: every k and mu of the material law / beta
    law, bond = read_params(out)
    assert law == "maxwell"
    assert bond == scale_params("maxwell", d["params"], 0.5)
    assert d["bond_params"] == bond
    gp_b, gpp_b = ve.moduli("maxwell", bond, w)
    np.testing.assert_allclose(0.5 * gp_b, gp, rtol=1e-9)       # measured 2e-16
    np.testing.assert_allclose(0.5 * gpp_b, gpp, rtol=1e-9)
    _, _, meta = read_param_file(out)
    assert meta["beta"] == 0.5 and meta["rmsd_pct"] == d["rmsd_pct"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_beta_from_record(tmp_path, capsys):
    xr = pytest.importorskip("xarray")
    w, gp, gpp = material1(20)
    ds = xr.Dataset({"storage_modulus": ("omega", gp, {"units": "Pa"}),
                     "loss_modulus": ("omega", gpp, {"units": "Pa"}),
                     "micro_macro_factor": ((), 0.8)},
                    coords={"omega": ("omega", w, {"units": "rad/s"})})
    rec = tmp_path / "rheo.nc"
    ds.to_netcdf(rec)
    assert read_micro_macro_factor(rec) == 0.8
    out = tmp_path / "p.toml"
    rc = main([str(rec), "--law", "maxwell", "--arms", "4", "--beta-from", str(rec),
               "--out", str(out)])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "beta = 0.8" in cap.out
    _, bond = read_params(out)
    assert sum(bond["mu"]) == pytest.approx(4256.2 / 0.8, rel=1e-9)     # measured 5e-16


def test_cli_burgers_split_table(tmp_path, capsys):
    w, gp, gpp = material1(100)
    data = write_table(tmp_path / "m1.csv", w, gp, gpp)
    out = tmp_path / "b.toml"
    rc = main([data, "--law", "burgers", "--split", "5", "--out", str(out), "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    d = json.loads(cap.out)
    assert len(d["ranges"]) == 5
    mu_m = [r["params"]["mu_m"] for r in d["ranges"]]
    assert all(np.diff(mu_m) < 0)
    # bound: each range fits better than the whole, a comparison, not an accuracy
    assert all(r["rmsd_pct"] < d["rmsd_pct"] for r in d["ranges"])
    for i in range(1, 6):
        law, p = read_params(tmp_path / f"b_range{i}.toml")
        assert law == "burgers" and p == d["ranges"][i - 1]["bond_params"]
    rc = main([data, "--law", "burgers", "--ranges", "0.6-1.9,2.7-8.1"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "sub-range fits" in cap.out and "mu_m" in cap.out


def _assert_clean_error(rc, cap, *needles):
    assert rc != 0
    assert "Traceback" not in cap.err and "Traceback" not in cap.out
    assert cap.err.strip()
    for n in needles:
        assert n in cap.err, cap.err


def test_cli_rejects_zero_or_negative_moduli(tmp_path, capsys):
    w, gp, gpp = material1(20)
    gpp[5] = 0.0
    data = write_table(tmp_path / "bad.csv", w, gp, gpp)
    rc = main([data, "--law", "maxwell", "--arms", "2"])
    _assert_clean_error(rc, capsys.readouterr(), "bad.csv", "line 7", "not positive")
    gp[3] = -10.0
    gpp[5] = 1.0
    data = write_table(tmp_path / "neg.csv", w, gp, gpp)
    rc = main([data, "--law", "burgers"])
    _assert_clean_error(rc, capsys.readouterr(), "line 5", "G'", "not positive")
    # with --drop-bad the row goes, with a warning, and the fit runs
    rc = main([data, "--law", "burgers", "--drop-bad"])
    cap = capsys.readouterr()
    assert rc == 0 and "warning" in cap.err and "line 5" in cap.err


def test_cli_rejects_non_numeric_rows(tmp_path, capsys):
    p = tmp_path / "text.csv"
    p.write_text("omega [rad/s], G' [Pa], G'' [Pa]\n1, 2, 3\n2, abc, 4\n3, 4, 5\n4, 5, 6\n")
    rc = main([str(p), "--law", "burgers"])
    _assert_clean_error(rc, capsys.readouterr(), "line 3", "non-numeric", "abc")


def test_cli_rejects_fewer_points_than_parameters(tmp_path, capsys):
    w, gp, gpp = material1(3)
    data = write_table(tmp_path / "few.csv", w, gp, gpp)
    rc = main([data, "--law", "burgers"])
    _assert_clean_error(rc, capsys.readouterr(), "3 data point", "4 parameters")
    w, gp, gpp = material1(8)
    data = write_table(tmp_path / "few8.csv", w, gp, gpp)
    rc = main([data, "--law", "maxwell", "--arms", "4"])
    _assert_clean_error(rc, capsys.readouterr(), "8 data point", "9 parameters")


def test_cli_usage_errors(tmp_path, capsys):
    rc = main([str(tmp_path / "missing.csv"), "--law", "maxwell"])
    _assert_clean_error(rc, capsys.readouterr(), "missing.csv")
    w, gp, gpp = material1(20)
    data = write_table(tmp_path / "m1.csv", w, gp, gpp)
    for argv, needle in (([data, "--law", "kelvin"], "kelvin"),
                         ([data, "--law", "maxwell", "--arms", "lots"], "lots"),
                         ([data, "--law", "maxwell", "--beta", "-1"], "-1"),
                         ([data, "--law", "maxwell", "--split", "2", "--ranges", "1-2"],
                          "not allowed"),
                         ([data, "--law", "burgers", "--arms", "3"], "--arms"),
                         ([data, "--law", "burgers", "--ranges", "700-800"], "no data point"),
                         ([data, "--law", "maxwell", "--modulus-unit", "psi"], "psi")):
        rc = main(argv)
        _assert_clean_error(rc, capsys.readouterr(), needle)
    assert main(["--help"]) == 0
    assert "tibpm calibrate" in capsys.readouterr().out


def test_cli_text_output_and_units(tmp_path, capsys):
    w, gp, gpp = material1(20)
    f = w / (2 * np.pi)
    data = write_table(tmp_path / "hz.txt", f, gp / 1e6, gpp / 1e6, header="freq_Hz Gp_MPa Gpp_MPa")
    rc = main([data, "--law", "maxwell", "--arms", "4"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "RMSD" in cap.out and "eta0" in cap.out and "tau_below_data" in cap.out
    # options override the header
    data = write_table(tmp_path / "plain.txt", w, gp / 1e3, gpp / 1e3, header="w G' G''")
    rc = main([data, "--law", "maxwell", "--arms", "4", "--modulus-unit", "kPa", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["zero_shear_viscosity"] == pytest.approx(4256.2, rel=1e-9)


# --------------------------------------------------------------------------- data readers


def test_read_table_units_sorting_and_columns(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("# a comment\nT [C], G'' [kPa], omega [rad/s], G' [kPa]\n"
                 "25, 2.5, 10, 1.5\n25, 0.7, 1, 0.5\n")
    d = read_rheo(p)
    np.testing.assert_array_equal(d.omega, [1.0, 10.0])
    np.testing.assert_array_equal(d.storage, [500.0, 1500.0])
    np.testing.assert_array_equal(d.loss, [700.0, 2500.0])
    q = tmp_path / "hz.tsv"
    q.write_text("frequency (Hz)\tstorage modulus (Pa)\tloss modulus (Pa)\n1\t2\t3\n")
    d = read_rheo(q)
    assert d.omega[0] == pytest.approx(2 * np.pi, rel=1e-12) and d.storage[0] == 2 and d.loss[0] == 3
    r = tmp_path / "noheader.dat"
    r.write_text("1 2 3\n0.5 1 1\n")
    d = read_rheo(r, omega_unit="Hz", modulus_unit="kPa")
    assert d.omega[0] == pytest.approx(np.pi, rel=1e-12) and d.storage[0] == 1e3
    e = tmp_path / "eu.csv"
    e.write_text("omega [rad/s];G' [Pa];G'' [Pa]\r\n1,5;2,5;3\r\n2;3;4\r\n")
    d = read_rheo(e)
    np.testing.assert_array_equal(d.storage, [2.5, 3.0])
    s = tmp_path / "commented.txt"
    s.write_text("# omega [rad/s] G' [MPa] G'' [MPa]\n1 2 3\n")
    assert read_rheo(s).storage[0] == 2e6


def test_read_bad_rows(tmp_path):
    p = tmp_path / "c.txt"
    p.write_text("omega G' G''\n1 2 3\n2 3 x\n3 -1 2\n4 5\n5 nan 1\n6 7 8\n")
    with pytest.raises(RheoDataError, match=r"c\.txt: line 3: non-numeric G'' value 'x'"):
        read_rheo(p)
    with pytest.warns(UserWarning, match="dropped 4 bad row"):
        d = read_rheo(p, drop_bad=True)
    np.testing.assert_array_equal(d.omega, [1.0, 6.0])
    e = tmp_path / "empty.csv"
    e.write_text("omega, G', G''\n")
    with pytest.raises(RheoDataError, match="no valid data rows"):
        read_rheo(e)
    h = tmp_path / "h.csv"
    h.write_text("omega, tan_delta\n1, 2\n")
    with pytest.raises(RheoDataError, match="no column for"):
        read_rheo(h)


def test_read_reptate(tmp_path):
    p = tmp_path / "s.tts"
    p.write_text("T=-35;CTg=14.65;Mw=13.5;chem=PI;\n"
                 "4.5E+0000 3.7E+0002 3.1E+0004 -39.9\n1.9E+0000 7.3E+0001 1.35E+0004 -29.9\n")
    d = read_rheo(p)
    np.testing.assert_array_equal(d.omega, [1.9, 4.5])
    np.testing.assert_array_equal(d.storage, [73.0, 370.0])
    np.testing.assert_array_equal(d.loss, [1.35e4, 3.1e4])   # column 3, not the 4th (-39.9)
    assert d.meta["reptate_parameters"]["Mw"] == "13.5"
    q = tmp_path / "bad.osc"
    q.write_text("1 2 3\n")
    with pytest.raises(RheoDataError, match="parameter line"):
        read_rheo(q)


def test_read_netcdf_record(tmp_path):
    xr = pytest.importorskip("xarray")
    ds = xr.Dataset({"storage_modulus": ("omega", [2.0, 1.0], {"units": "kPa"}),
                     "loss_modulus": ("omega", [4.0, 3.0], {"units": "Pa"})},
                    coords={"omega": [2.0, 1.0]}, attrs={"micro_macro_factor": 0.25})
    ds.to_netcdf(tmp_path / "r.nc")
    d = read_rheo(tmp_path / "r.nc")
    np.testing.assert_array_equal(d.omega, [1.0, 2.0])
    np.testing.assert_array_equal(d.storage, [1e3, 2e3])
    np.testing.assert_array_equal(d.loss, [3.0, 4.0])        # its own variable and units
    assert d.micro_macro_factor == 0.25
    xr.Dataset({"x": ("i", [1.0])}).to_netcdf(tmp_path / "other.nc")
    with pytest.raises(RheoDataError, match="storage_modulus"):
        read_rheo(tmp_path / "other.nc")
    with pytest.raises(RheoDataError, match="micro_macro_factor"):
        read_micro_macro_factor(tmp_path / "other.nc")


# --------------------------------------------------------------------------- parameter files


def test_paramfile_round_trip(tmp_path):
    p = {"k": [3067.0, 1.389e4, 3.98e6, 4065.6], "mu": [1 / 3, 108.7, float("inf"), 373.4],
         "k_e": 7422.8}
    f = tmp_path / "p.toml"
    write_params(f, "maxwell", p, {"rmsd_pct": 0.05, "source": 'a "quoted" \\ name',
                                   "range": [0.6, 1.9], "skip": None})
    assert read_params(f) == ("maxwell", p)
    law, q, meta = read_param_file(f)
    assert meta == {"rmsd_pct": 0.05, "source": 'a "quoted" \\ name', "range": [0.6, 1.9]}
    text = f.read_text()
    assert text.startswith("# ") and 'law = "maxwell"' in text and "[params]" in text
    b = ve.BURGERS_SETS[3]["params"]
    write_params(f, "burgers", b)
    assert read_params(f) == ("burgers", b)
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = {"k": list(10 ** rng.uniform(-5, 12, 3)), "mu": list(10 ** rng.uniform(-5, 12, 3)),
             "k_e": float(10 ** rng.uniform(-300, 300))}
        write_params(f, "maxwell", x)
        assert read_params(f)[1] == x


def test_paramfile_errors_name_file_and_key(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('law = "burgers"\n[params]\nk_m = 1.0\nmu_m = 2.0\nk_k = 3.0\nmu_kk = 4.0\n')
    with pytest.raises(ParamFileError, match=r"bad\.toml.*'mu_kk'"):
        read_params(f)
    f.write_text('law = "maxwell"\nlaws = 1\n[params]\n')
    with pytest.raises(ParamFileError, match=r"bad\.toml.*'laws'"):
        read_params(f)
    f.write_text('law = "maxwell"\n[params]\nk = [1.0]\nmu = [-1.0]\nk_e = 0.0\n')
    with pytest.raises(ParamFileError, match=r"bad\.toml.*'mu\[0\]'"):
        read_params(f)
    f.write_text("law = \n")
    with pytest.raises(ParamFileError, match="not valid TOML"):
        read_params(f)
    with pytest.raises(ParamFileError, match="cannot read"):
        read_params(tmp_path / "none.toml")
    with pytest.raises(ParamFileError, match="'k_e'"):
        write_params(f, "maxwell", {"k": [1.0], "mu": [1.0], "k_e": -1.0})
