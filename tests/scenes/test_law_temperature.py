"""law.temperature: a calibrated law shifted by its master curve's a_T (and b_T), the rule
G*_T(ω) = b_T G*_ref(a_T ω) (tibpm.laws.scaling.shift_params), within the fitted range only.
Known shifts: WLF C₁ = 8.86, C₂ = 101.6 K about T_ref = 150 °C; the reference law material 1.
No Taichi run (scenes are loaded, not run)."""

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve
from tibpm.analysis.shift import wlf_log10_shift
from tibpm.io.paramfile import write_params
from tibpm.laws.scaling import shift_params
from tibpm.scenes.loader import SceneError, load_scene

M1 = ve.MATERIAL_1
T_REF = 423.15
TEMPS = [413.15, 423.15, 433.15, 443.15]
WLF = {"C1": 8.86, "C2 [K]": 101.6}
BURGERS = {"k_m": 1.36e4, "mu_m": 1.325e5, "k_k": 3.24e4, "mu_k": 1.55e4}


def _shift_meta(model="wlf", log10_b=(0.0, 0.0, 0.0, 0.0)):
    la = wlf_log10_shift(TEMPS, T_REF, WLF["C1"], WLF["C2 [K]"])
    return {"temperatures_K": TEMPS, "t_ref_K": T_REF, "model": model,
            "log10_a": la.tolist(), "log10_a_sd": [0.0] * 4, "log10_b": list(log10_b),
            "log10_b_sd": [0.0] * 4, "model_params": WLF if model == "wlf" else {},
            "model_sd": {}, "rms_log": 0.0, "dof": 1}


@pytest.mark.parametrize("law, params", [("maxwell", M1), ("burgers", BURGERS),
                                         ("kelvin_voigt", {"k": 1e4, "mu": 300.0})])
def test_shifted_law_is_the_reference_law_at_a_t_omega_times_b_t(law, params):
    """Planted fault (viscosities times a_T only, not a_T b_T) fails by the factor b_T = 1.3."""
    w = np.geomspace(1e-2, 1e4, 25)
    a_t, b_t = 0.037, 1.3
    shifted = shift_params(law, params, a_t, b_t)
    np.testing.assert_allclose(ve.complex_modulus(law, shifted, w),
                               b_t * ve.complex_modulus(law, params, a_t * w), rtol=1e-12)


def test_shift_params_refuses_bad_factors():
    with pytest.raises(ValueError, match="a_T"):
        shift_params("maxwell", M1, -1.0)


def _scene(tmp_path, temperature, meta=None):
    path = tmp_path / "m1.toml"
    write_params(path, "maxwell", M1, {"shift": meta or _shift_meta()})
    return load_scene("periodic_cell", [f'law.file="{path}"',
                                        f'law.temperature="{temperature}"'])


def test_scene_law_temperature_shifts_by_wlf(tmp_path):
    """At 160 °C the bond law is material 1 with τ_i × a_T, a_T = 10^(−8.86·10/111.6) = 0.161
    (WLF by hand), the same in K; at T_ref the file's law unchanged."""
    a_t = 10 ** (-8.86 * 10 / 111.6)
    for text in ("160 C", "433.15 K"):
        scene = _scene(tmp_path, text)
        p = scene.law_params
        np.testing.assert_allclose(p["mu"], np.array(M1["mu"]) * a_t, rtol=1e-12)
        np.testing.assert_allclose(p["k"], M1["k"], rtol=1e-12)
    np.testing.assert_allclose(_scene(tmp_path, "150 C").law_params["mu"], M1["mu"], rtol=1e-12)


def test_scene_law_temperature_with_vertical_shift_interpolates_b_t(tmp_path):
    """log10 b_T = 0.1 at 433.15 K, 0 at 423.15 K: at 155 °C b_T = 10^0.05 (linear in T)."""
    meta = _shift_meta(log10_b=(0.0, 0.0, 0.1, 0.1))
    p = _scene(tmp_path, "155 C", meta).law_params
    a_t, b_t = 10 ** float(wlf_log10_shift(428.15, T_REF, 8.86, 101.6)), 10 ** 0.05
    w = np.geomspace(0.1, 1e3, 9)
    np.testing.assert_allclose(ve.complex_modulus("maxwell", p, w),
                               b_t * ve.complex_modulus("maxwell", M1, a_t * w), rtol=1e-12)


@pytest.mark.parametrize("text, message", [
    ("200 C", "outside the fitted range 413.15-443.15 K"),
    ("150", "expected a number and its unit"),
    ("hot C", "is not a number")])
def test_scene_law_temperature_refused_outside_range_or_without_unit(tmp_path, text, message):
    with pytest.raises(SceneError, match=message):
        _scene(tmp_path, text)


def test_scene_law_temperature_needs_a_master_curve_file(tmp_path):
    path = tmp_path / "plain.toml"
    write_params(path, "maxwell", M1, {})
    with pytest.raises(SceneError, match="holds no master curve"):
        load_scene("periodic_cell", [f'law.file="{path}"', 'law.temperature="150 C"'])
    with pytest.raises(SceneError, match="needs law.file"):
        load_scene("periodic_cell", ['law.temperature="150 C"'])
