"""The oscillatory rheometer (scene ``oscillatory_shear``) against the laws' analytic moduli.

Facts checked (physics.md, "Micro to macro" and "Oscillatory test"):
- in the quasi-static linear regime G*_sim = β · G*_law for every ω (correspondence principle),
  so |G*_sim/β − G*_law| / |G*_law| is small on a small lattice, in shear and in compression:
  material 1 (generalized Maxwell) measured ≤ 7.4e-5 (shear 5.6e-5), bound 3e-4; the first
  Burgers set fitted to it (0.6–1.9 rad/s) measured ≤ 1.04e-3 (shear at 19.5 rad/s), bound
  3e-3. The sample-inertia correction dropped from G′ moves material 1 by 0.8–1.4 %;
- in compression on the cubic lattice β = πR_b²/L² (1 with area-matched bonds, π/16 with
  R_b = r/2, L = 2r): measured 4.9e-5 off in both, bound 2e-4;
- the mass scaling takes the static β of the bond-network solve (the closed form on the cubic
  slab), and so does the normalisation by default; the compression checks take the β of the
  elastic run (``run.beta_method = "elastic"``), the engine's own;
- the record is self-describing (units and long_name on every variable) and ``tibpm analyze``
  prints the table and writes the plot; the scene compiles no gravity or wall term.
"""

import math
import time
import tomllib

import numpy as np
import pytest

SMALL = [4, 4, 5]
OMEGAS = [0.6, 19.5, 632.0]          # rad/s: the ends and the middle of the default sweep
BOUND = 3e-4                          # on |G*_sim/β − G*_law| / |G*_law|, material 1 (≤ 7.4e-5)
BURGERS_BOUND = 3e-3                  # the same, the Burgers set (measured ≤ 1.04e-3)
BETA_TOL = 2e-4                       # on β in compression (measured 4.9e-5)
BURGERS_1 = {"name": "burgers", "mu_m": 1.325e5, "mu_k": 1.55e4, "k_m": 1.36e4, "k_k": 3.24e4}


def _scene(mode="shear", law=None, omegas=OMEGAS, bonds=None, beta_method="static"):
    """The packaged scene on the small lattice. The law table is replaced as a whole (a
    ``--set law.name=burgers`` override would keep the scene file's Maxwell k and μ)."""
    from tibpm.scenes.loader import find_scene, validate_scene

    with open(find_scene("oscillatory_shear"), "rb") as fh:
        data = tomllib.load(fh)
    data["packing"]["cells"] = list(SMALL)
    data["run"]["omega"] = list(omegas)
    data["run"]["mode"] = mode
    data["run"]["beta_method"] = beta_method
    if law is not None:
        data["law"] = dict(law)
    if bonds:
        data["bonds"].update(bonds)
    return validate_scene(data)


def _run(scene, out):
    import xarray as xr

    from tibpm.scenes import oscillatory_shear as osc

    t0 = time.perf_counter()
    path = osc.run(scene, out, progress=False, echo=None)
    wall = time.perf_counter() - t0
    return path, xr.open_dataset(path).load(), wall


def _errors(ds):
    beta = float(ds.micro_macro_factor)
    g_sim = (ds.storage_modulus.values + 1j * ds.loss_modulus.values) / beta
    g_law = ds.storage_modulus_law.values + 1j * ds.loss_modulus_law.values
    return np.abs(g_sim - g_law) / np.abs(g_law)


@pytest.fixture(scope="module")
def material1_shear(taichi, tmp_path_factory):
    out = tmp_path_factory.mktemp("m1_shear")
    return _run(_scene("shear"), out)


def _check_bound(ds, label, bound=BOUND):
    err = _errors(ds)
    assert ds.sizes["omega"] == len(OMEGAS)
    assert np.all(np.isfinite(err)), f"{label}: non-finite moduli {err}"
    # the record's own error column is the same quantity
    np.testing.assert_allclose(ds.relative_error.values, err, rtol=1e-9, atol=1e-15)
    worst = int(np.argmax(err))
    assert err.max() <= bound, (f"{label}: error {err[worst] * 100:.4f} % at ω = "
                                f"{OMEGAS[worst]} rad/s exceeds {bound * 100:.2f} % "
                                f"(all: {np.round(err * 100, 4)} %)")


def test_material1_shear_matches_the_law_under_60_s(material1_shear):
    _, ds, wall = material1_shear
    _check_bound(ds, "material 1, shear")
    assert ds.attrs["law"] == "maxwell" and ds.attrs["mode"] == "shear"
    # the time budget of one small run: three frequencies on a small lattice, Taichi
    # compilation included
    # bound: a time limit on a shared machine, not an accuracy
    assert wall < 60.0, f"run took {wall:.1f} s (limit 60 s)"
    assert float(ds.attrs["wall_time_s"]) < 60.0   # bound: a time limit, not an accuracy


def test_material1_compression_matches_the_law_and_beta_area_matched(taichi, tmp_path):
    # β of the elastic run: the engine's β, not the static solve's
    _, ds, _ = _run(_scene("compression", beta_method="elastic"), tmp_path)
    _check_bound(ds, "material 1, compression")
    assert ds.attrs["mode"] == "compression"
    # area-matched bonds on the cubic lattice: πR_b² = L², β = 1
    beta = float(ds.micro_macro_factor)
    assert abs(beta - 1.0) <= BETA_TOL, f"β = {beta:.6f}, expected 1 within {BETA_TOL}"


@pytest.mark.parametrize("mode", ["shear", "compression"])
def test_burgers_first_set_matches_the_law(taichi, tmp_path, mode):
    _, ds, _ = _run(_scene(mode, law=BURGERS_1), tmp_path)
    assert ds.attrs["law"] == "burgers"
    _check_bound(ds, f"Burgers 0.6–1.9 set, {mode}", BURGERS_BOUND)


def test_beta_in_compression_is_bond_area_over_length_squared(taichi, tmp_path):
    # R_b = 0.5 r, L = 2r (touching spheres): β = π (r/2)² / (2r)² = π/16
    sc = _scene("compression", omegas=[19.5],
                bonds={"radius_mode": "fraction", "radius_fraction": 0.5}, beta_method="elastic")
    _, ds, _ = _run(sc, tmp_path)
    beta = float(ds.micro_macro_factor)
    expected = math.pi * 0.5 ** 2 / 2.0 ** 2
    assert abs(beta / expected - 1) <= BETA_TOL, f"β = {beta:.6f}, expected π/16 = {expected:.6f}"
    assert _errors(ds).max() <= BOUND


def test_mass_scaling_takes_the_static_beta(material1_shear):
    """S = β_static |G*_law(ω)| (π/(H ω₁))² / ρ_eff with ω₁ = quasi_static_ratio × ω: the
    static β of the slab's bond-network solve, here the closed form α(N−1)/(2N−3), needs no
    elastic run (a distributed sweep starts every frequency at once); by default it is also
    the β that normalises G*_sim (``run.beta_method = "static"``)."""
    from tibpm.mechanics.micro_macro import cubic_slab_beta
    from tibpm.scenes.rheometer_slab import build_slab

    _, ds, _ = material1_shear
    scene = _scene("shear")
    static = float(ds.static_micro_macro_factor)
    assert abs(static / float(cubic_slab_beta(SMALL[2], 1.0, "shear")) - 1) <= 1e-9
    system, h, area = build_slab(scene)
    rho_eff = system.mass[system.group == 0].sum() / (area * h)
    omega = ds.omega.values
    g_law = np.hypot(ds.storage_modulus_law.values, ds.loss_modulus_law.values)
    omega1 = scene["run"]["quasi_static_ratio"] * omega
    expected = static * g_law * (math.pi / (h * omega1)) ** 2 / rho_eff
    np.testing.assert_allclose(ds.mass_scaling.values, expected, rtol=1e-12)
    assert float(ds.micro_macro_factor) == static
    assert ds.attrs["beta_method"] == "static"


def test_record_units_long_names_and_analyze(material1_shear, tmp_path, capsys):
    from tibpm.cli.main import main

    path, ds, _ = material1_shear
    for name in list(ds.data_vars) + list(ds.coords):
        attrs = ds[name].attrs
        assert attrs.get("units"), f"{name}: no units"
        assert attrs.get("long_name"), f"{name}: no long_name"
    assert ds["storage_modulus"].attrs["units"] == "Pa"
    assert ds["omega"].attrs["units"] == "rad/s"
    for key in ("wall_time_s", "particles", "bonds", "law", "law_parameters", "scene_toml"):
        assert key in ds.attrs, f"attribute {key} missing"

    png = tmp_path / "moduli.png"
    assert main(["analyze", str(path), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "micro-macro factor" in out and "error [%]" in out
    rows = [ln for ln in out.splitlines() if ln.split() and ln.split()[0] in ("0.6", "19.5")]
    assert len(rows) == 2, out
    assert f"{float(ds.storage_modulus[0]) / float(ds.micro_macro_factor):.6g}" in out
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 5000


def test_describe_compiles_no_gravity_or_wall(capsys):
    from tibpm.cli.main import main

    assert main(["scene", "describe", "oscillatory_shear"]) == 0
    out = capsys.readouterr().out
    lines = out.split("# force terms compiled and run:", 1)[1].splitlines()
    terms = [ln.strip("# -").strip() for ln in lines if ln.strip().startswith("#   -")]
    compiled = [t for t in terms if not t.startswith("not compiled")]
    assert any(t.startswith("bond normal force") for t in compiled), terms
    assert any(t == "prescribed motion of groups 1, 2" for t in compiled), terms
    for t in compiled:
        assert "gravity" not in t.lower() and "wall" not in t.lower(), t
    skipped = [t for t in terms if t.startswith("not compiled")]
    assert skipped and "gravity" in skipped[0] and "wall" in skipped[0]
