"""Scene ``periodic_cell``: the bulk micro–macro factors of a fully periodic deforming cell.

Facts checked:
- cubic lattice (area-matched bonds, free rotations): shear factor α/2 and bulk factor 1/3
  within 1e-7 (measured 1.8e-8, 2.3e-8), uniaxial-strain factor 1 and Poisson ratio 0 within
  1e-9 (measured 1.6e-13, 1.0e-13: the floor for a dynamic run) (closed forms of physics.md,
  "Micro to macro"), for α = 1 and 0.3;
- fcc and a small random packing: the four factors within 6e-4 (measured 1.7e-4; Poisson ratio
  within 1e-4, measured 2.2e-5) of the static homogenisation oracle of the same packing
  (tibpm.mechanics.network_solver), which the dynamic cell need not match to round-off: its
  non-affine fluctuations carry inertia ((ω/ω₁)² with ω₁ = 30 ω) and its strain amplitude is
  finite;
- the oscillatory mode with material 1: G* of the cell = C66 × G*_law within 1e-4 at 2 ω
  (measured 2.2e-5).
"""

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import periodic_cell as pc

FACTORS = ("shear_factor", "bulk_factor", "uniaxial_strain_factor", "poisson_ratio")


def _run(tmp_path, overrides):
    scene = load_scene("periodic_cell", overrides)
    path = pc.run(scene, tmp_path, progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_cubic_lattice_closed_forms(taichi, tmp_path, alpha):
    ds = _run(tmp_path, ["packing.cells=[3, 3, 3]", f"bonds.alpha={alpha}"])
    assert ds.attrs["status"] == "complete"
    assert abs(float(ds.shear_factor) / (alpha / 2) - 1) < 1e-7
    assert abs(float(ds.uniaxial_strain_factor) - 1) < 1e-9
    assert abs(float(ds.bulk_factor) * 3 - 1) < 1e-7
    assert abs(float(ds.poisson_ratio)) < 1e-9
    assert float(ds.coordination_number) == 6.0


@pytest.mark.parametrize("packing", [
    ["packing.kind=fcc", "packing.cells=[2, 2, 2]", "bonds.alpha=0.3"],
    ["packing.kind=random", "packing.box=[4e-3, 4e-3, 4e-3]", "packing.solid_fraction=0.524",
     "bonds.lambda=1.2"]])
def test_fcc_and_random_match_the_static_oracle(taichi, tmp_path, packing):
    ds = _run(tmp_path, packing)
    for name in FACTORS:
        got, oracle = float(ds[name]), float(ds[f"{name}_oracle"])
        if name == "poisson_ratio":
            assert abs(got - oracle) < 1e-4, (name, got, oracle)
        else:
            assert abs(got / oracle - 1) < 6e-4, (name, got, oracle)


def test_oscillatory_shear_gives_the_law_times_the_shear_factor(taichi, tmp_path):
    ds = _run(tmp_path, ["packing.cells=[3, 3, 3]", "run.mode=oscillatory",
                         "run.omega=[0.6, 632.0]"])
    assert np.all(ds.relative_error.values < 1e-4), ds.relative_error.values


def test_one_whole_period_must_be_fitted():
    with pytest.raises(SceneError, match="run.periods"):
        load_scene("periodic_cell", ["run.periods=1.5", "run.skip_periods=1.0"])
