"""Large-amplitude oscillatory shear on the rheometer scene (cubic 3×3×5, material 1, one ω).

Facts checked: the stress's third harmonic comes from the bonds' finite kinematics alone and
grows as γ₀² (a response odd in γ: I₃/I₁ ∝ γ₀² at small γ₀) — from γ₀ = 0.01 to 0.1 the ratio
grows 100× within 20 %; it stays below 1e-5 at γ₀ = 0.01; G′ softens at γ₀ = 0.1 and the
record keeps the strain and stress series of the Lissajous loop; γ₀ above 1 is refused.
"""

import tomllib

import numpy as np
import pytest


def _scene(gamma0):
    from tibpm.scenes.loader import find_scene, validate_scene

    with open(find_scene("oscillatory_shear"), "rb") as fh:
        data = tomllib.load(fh)
    data["packing"]["cells"] = [3, 3, 5]
    data["run"].update(omega=[19.4734], strain_amplitude=gamma0)
    return validate_scene(data)


def test_third_harmonic_grows_as_strain_squared(taichi, tmp_path):
    import xarray as xr

    from tibpm.scenes import oscillatory_shear as osc

    out = {}
    for g in (0.01, 0.1):
        ds = xr.open_dataset(osc.run(_scene(g), tmp_path / str(g), progress=False,
                                     echo=None)).load()
        out[g] = ds
    i3 = {g: float(ds.harmonic_ratio_3[0]) for g, ds in out.items()}
    assert i3[0.01] < 1e-5, i3
    assert 99.85 < i3[0.1] / i3[0.01] < 100.15, i3      # I₃ ∝ γ₀²: measured 0.037 off 100
    gp = {g: float(ds.storage_modulus[0]) for g, ds in out.items()}
    assert gp[0.1] < gp[0.01], gp
    # β is the small-strain factor whatever γ₀
    assert float(out[0.1].micro_macro_factor) == pytest.approx(
        float(out[0.01].micro_macro_factor), rel=1e-12)
    strain = out[0.1].strain.values[0]
    assert np.nanmax(np.abs(strain)) == pytest.approx(0.1, rel=1e-12)
    assert np.isfinite(out[0.1].stress.values[0][np.isfinite(strain)]).all()


def test_strain_amplitude_above_one_is_refused():
    from tibpm.scenes.loader import SceneError

    with pytest.raises(SceneError, match="run.strain_amplitude = 1.5"):
        _scene(1.5)
