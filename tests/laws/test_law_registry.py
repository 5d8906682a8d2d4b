"""Laws by registry: a law defined in this file alone, registered with
:func:`tibpm.laws.register_law`, runs through ``bond_response``, a scene and ``tibpm calibrate``
with nothing in ``tibpm/`` changed; the import rules (the analysis layer imports no Taichi, the
laws import no analysis, no cycle between the laws' modules); no law-name dispatch outside
``tibpm/laws``.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tibpm.laws import BondLaw, LAWS, Param, register_law
from tibpm.laws.base import flip_stiffness, held

TIBPM = Path(__file__).resolve().parents[2] / "tibpm"


class StandardLinearSolid(BondLaw):
    """Zener solid written here from scratch: a spring k_0 [Pa] in parallel with one Maxwell arm
    (k_1 [Pa], μ_1 [Pa·s]). History (arm stress, spring stress); the arm by the exact
    exponential update s' = e^{−z} s + k_1 (1 − e^{−z})/z Δe, z = Δt k_1/μ_1."""

    name = "test_zener"
    parameters = (Param("k_0", "Pa", "equilibrium spring"), Param("k_1", "Pa", "arm spring"),
                  Param("mu_1", "Pa·s", "arm dashpot"))
    history_per_channel = 2

    def coefficients(self, dt):
        p = self.params
        z = dt * p["k_1"] / p["mu_1"]
        return np.array([math.exp(-z), p["k_1"] * -math.expm1(-z) / z, p["k_0"]])

    def stability_terms(self, dt):
        p = self.params
        return p["k_0"] + float(flip_stiffness([p["k_1"]], [p["mu_1"]], dt, "exponential")[0]), 0.0

    def advance(self, h, de, coef):
        arm = held(coef[0] * h[0] + coef[1] * de)
        spring = held(h[1] + coef[2] * de)
        return [arm, spring], arm + spring

    def stress_of(self, h):
        return h[0] + h[1]

    def as_maxwell_arms(self):
        p = self.params
        return {"k": [p["k_1"]], "mu": [p["mu_1"]], "k_e": p["k_0"]}


ZENER = {"k_0": 2.0e5, "k_1": 8.0e5, "mu_1": 4.0}


@pytest.fixture
def zener():
    register_law(StandardLinearSolid)
    yield StandardLinearSolid.name
    LAWS.pop(StandardLinearSolid.name)


def test_register_law_refuses_bad_or_clashing_laws(zener):
    class Clash(StandardLinearSolid):
        pass

    with pytest.raises(ValueError, match="already registered"):
        register_law(Clash)
    with pytest.raises(TypeError, match="BondLaw"):
        register_law(dict)
    assert "kelvin_voigt" in LAWS and LAWS[zener] is StandardLinearSolid


def test_registered_law_closed_forms_and_bond_response(taichi, zener):
    """tibpm.analysis and bond_response know the law by name: G* of a spring plus one arm, and
    the exact ramp response σ = k_0 ε + μ_1 r (1 − e^{−t/τ}) to 1e-10."""
    from tibpm.analysis import viscoelastic as ve
    from tibpm.laws import bond_response

    w = np.geomspace(1e2, 1e7, 11)
    tau = ZENER["mu_1"] / ZENER["k_1"]
    x = w * tau
    g = ve.complex_modulus(zener, ZENER, w)
    assert np.allclose(g, ZENER["k_0"] + ZENER["k_1"] * (x * x + 1j * x) / (1 + x * x), rtol=1e-14)
    assert ve.zero_shear_viscosity(zener, ZENER) == ZENER["mu_1"]
    with pytest.raises(ValueError, match="'k_1'"):
        ve.check_params(zener, {"k_0": 1.0, "k_1": -1.0, "mu_1": 1.0})
    dt, r = tau / 50, 2.0
    t = dt * np.arange(500)
    s = bond_response(zener, ZENER, r * t, dt)
    exact = ZENER["k_0"] * r * t - ZENER["mu_1"] * r * np.expm1(-t / tau)
    assert np.max(np.abs(s - exact)) < 1e-10 * np.max(np.abs(exact))


def test_registered_law_runs_a_scene(taichi, zener, tmp_path):
    """``tibpm scene run free_vibration`` (in-process) with the law set by name: complete, the
    strain decays (the arm damps the oscillation) and the record names the law."""
    import xarray as xr

    from tibpm.cli.main import main

    sets = [f"law.name={zener}"] + [f"law.{k}={v}" for k, v in ZENER.items()]
    argv = ["scene", "run", "free_vibration", "--out", str(tmp_path), "--quiet"]
    assert main(argv + [a for s in sets for a in ("--set", s)]) == 0
    ds = xr.open_dataset(tmp_path / "free_vibration.nc")
    assert ds.attrs["status"] == "complete" and ds.attrs["law"] == zener
    assert json.loads(ds.attrs["law_parameters"]) == ZENER
    u = ds.mean_bond_strain.values
    # bound: decays at all (the scene's decay rate is checked in test_kelvin_voigt), not an accuracy
    assert np.all(np.isfinite(u)) and np.max(np.abs(u[-len(u) // 5:])) < 0.5 * abs(u[0])


def test_registered_law_is_calibrated(tmp_path, capsys, zener):
    """``tibpm calibrate --law test_zener`` (in-process, the generic fit of the closed-form G*)
    recovers the three parameters to 1e-7 from exact data around ω = 1/τ."""
    from tibpm.analysis import viscoelastic as ve
    from tibpm.cli.calibrate import main

    tau = ZENER["mu_1"] / ZENER["k_1"]
    w = np.geomspace(0.01 / tau, 100 / tau, 30)
    gp, gpp = ve.moduli(zener, ZENER, w)
    data = tmp_path / "zener.csv"
    data.write_text("omega G' G''\n" + "".join(
        f"{a!r} {b!r} {c!r}\n" for a, b, c in zip(w.tolist(), gp.tolist(), gpp.tolist())))
    rc = main([str(data), "--law", zener, "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    fit = json.loads(cap.out)["params"]
    for key, value in ZENER.items():
        assert fit[key] == pytest.approx(value, rel=1e-9), key    # measured 4e-16


def test_unregistered_law_is_refused_by_name(capsys):
    from tibpm.cli.main import main

    assert main(["scene", "describe", "free_vibration", "--set", "law.name=test_zener"]) == 2
    assert "test_zener" in capsys.readouterr().err


# ----------------------------------------------------------------------------- import rules

def _fresh(code):
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)


def test_analysis_imports_no_taichi():
    res = _fresh("import sys; import tibpm.analysis, tibpm.analysis.frequency_fit, tibpm.cli.calibrate, tibpm.scenes.loader; "
                 "bad = [m for m in sys.modules if m == 'taichi' or m.startswith('taichi.')]; "
                 "assert not bad, bad")
    assert res.returncode == 0, res.stderr


def test_laws_import_no_analysis_and_no_taichi():
    res = _fresh("import sys; import tibpm.laws; "
                 "bad = [m for m in sys.modules if m.startswith(('tibpm.analysis', 'taichi'))]; "
                 "assert not bad, bad")
    assert res.returncode == 0, res.stderr


def test_laws_modules_have_no_import_cycle():
    """No module of tibpm/laws imports the package itself (``from . import``) or a module that
    imports it back: every laws module is importable first in a fresh interpreter."""
    for path in sorted((TIBPM / "laws").glob("*.py")):
        text = path.read_text()
        assert not re.search(r"^\s*from \. import", text, re.M), path.name
        imported = re.findall(r"^\s*(?:from|import) (\S+)", text, re.M)
        assert not any("analysis" in m for m in imported), (path.name, imported)
        res = _fresh(f"import tibpm.laws.{path.stem}")
        assert res.returncode == 0, (path.name, res.stderr)


def test_no_law_name_dispatch_outside_the_laws():
    """No comparison with or lookup by a registered law's name outside tibpm/laws (names may
    appear in text and as data: defaults, error messages, the reference elastic run)."""
    names = "|".join(LAWS)
    dispatch = re.compile(rf"""(==|!=|\bin\b)\s*\(?\s*["'](?:{names})["']|["'](?:{names})["']\s*(==|!=)"""
                          rf"""|\bif\b[^\n]*["'](?:{names})["']""")
    hits = []
    for path in TIBPM.rglob("*.py"):
        if "laws" in path.relative_to(TIBPM).parts[:1]:
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if dispatch.search(line):
                hits.append(f"{path.relative_to(TIBPM)}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)
