"""The rheometer with the nodal-volume term (issue 15): material 1's G*(ω) in shear is the same
within 0.5 % (measured: 2e-5) with K = 1e8 Pa added, at 0.6 and 632 rad/s. That K is ν = 0.49 at
the law's glassy modulus k_g = k_e + Σk = 4.008e6 Pa on the cubic lattice (ν = K/(k_g + 2K) =
0.4902 along a box axis; isotropic with G = k_g/2, (3K' − 2G)/(2(3K' + G)) = 0.4902 with
K' = K + k_g/3), and more at every lower frequency, where |G*| is smaller; the stable step shrinks with the term; a
target ν and the compression mode are refused by name."""

import pytest
import xarray as xr

from tibpm.scene import SceneError, load_scene
from tibpm.scenes import oscillatory_shear

OMEGA = ["run.omega=[0.6, 632.0]"]


def _run(tmp_path, overrides):
    scene = load_scene("oscillatory_shear", OMEGA + overrides)
    path = oscillatory_shear.run(scene, tmp_path, progress=False, echo=lambda *a: None)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_shear_moduli_unchanged_by_the_bulk_term(taichi, tmp_path):
    plain = _run(tmp_path / "plain", [])
    stiff = _run(tmp_path / "stiff", ["volumetric.bulk_modulus=1.0e8"])
    for name in ("storage_modulus", "loss_modulus"):
        a, b = plain[name].values, stiff[name].values
        assert abs(b / a - 1).max() < 5e-3, (name, a, b)
    assert (stiff.time_step.values < plain.time_step.values).all()


@pytest.mark.parametrize("extra", [["volumetric.poisson_ratio=0.49"],
                                   ["volumetric.bulk_modulus=1.0e8", "run.mode=compression"]])
def test_what_the_rheometer_refuses(extra):
    with pytest.raises(SceneError, match="volumetric"):
        load_scene("oscillatory_shear", extra)
