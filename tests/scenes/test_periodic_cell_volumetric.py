"""Scene ``periodic_cell`` with the volumetric term: a random packing reaches each
target Poisson ratio (0.1, 0.3, 0.45, 0.49) within 0.01 in the dynamic deforming cell, with the
shear modulus within 1 % of its target (the static homogenisation's, from which K/k was solved)
and the confined (oedometric) modulus σ_zz/ε_zz = K + 4G/3 within 1 %;
the cubic lattice with K = 2k gives ν = K/(k + 2K) = 0.4 within 0.005; a target ν in the
oscillatory mode is refused by name."""

import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import periodic_cell as pc

RANDOM = ["packing.kind=random", "packing.box=[3.0e-3, 3.0e-3, 3.0e-3]",
          "packing.solid_fraction=0.55", "packing.radius=0.3e-3", "packing.radius_std=0.05e-3",
          "packing.seed=5", "bonds.lambda=1.15", "bonds.alpha=1.0", "bonds.moments=true"]


def _run(tmp_path, overrides):
    path = pc.run(load_scene("periodic_cell", overrides), tmp_path, progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


@pytest.mark.parametrize("nu", [0.1, 0.3, 0.45, 0.49])
def test_random_packing_reaches_the_target_poisson_ratio(taichi, tmp_path, nu):
    ds = _run(tmp_path, RANDOM + [f"volumetric.poisson_ratio={nu}"])
    assert ds.attrs["status"] == "complete"
    assert abs(float(ds.poisson_ratio) - nu) < 0.01, float(ds.poisson_ratio)
    assert abs(float(ds.shear_factor) / float(ds.shear_factor_oracle) - 1) < 2e-4  # 4.2e-5
    assert float(ds.poisson_ratio_target) == nu and float(ds.volumetric_bulk_modulus) > 0
    # confined (oedometric) compression: σ_zz/ε_zz = K + 4G/3 of the same material
    oedometric = float(ds.bulk_factor) + 4.0 / 3.0 * float(ds.shear_factor)
    assert abs(float(ds.uniaxial_strain_factor) / oedometric - 1) < 0.01


def test_cubic_lattice_with_the_term(taichi, tmp_path):
    ds = _run(tmp_path, ["packing.cells=[3, 3, 3]", "volumetric.bulk_modulus=2.0e6"])
    # measured 6.7e-16 and 1.7e-13: bounds at the floor of a dynamic run
    assert abs(float(ds.poisson_ratio) - 0.4) < 1e-9
    assert abs(float(ds.uniaxial_strain_factor) - 3.0) < 3 * 1e-9


def test_a_target_poisson_ratio_needs_the_static_mode():
    with pytest.raises(SceneError, match="volumetric.poisson_ratio"):
        load_scene("periodic_cell", ["run.mode=oscillatory", "volumetric.poisson_ratio=0.3"])
