"""Scene size_convergence: the compression test of one sample volume at three resolutions."""

import math
import os

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import size_convergence as sc

FAST = ["run.periods=1.5", "run.skip_periods=0.5"]


def test_cubic_cells_count_plates_in():
    assert sc.cubic_cells(172) == [6, 6, 5]
    assert sc.cubic_cells(666) == [9, 9, 8]
    assert sc.cubic_cells(1688) == [12, 12, 12]


def test_richardson_recovers_a_known_limit():
    h = np.array([0.946, 0.614, 0.454])
    limit, p, first = sc.richardson(h, 5.0 + 3.0 * h ** 1.5)
    assert limit == pytest.approx(5.0, rel=1e-9)
    assert p == pytest.approx(1.5, rel=1e-12)   # measured 2.7e-15
    limit, p, first = sc.richardson(h, 5.0 + 3.0 * h)
    assert first == pytest.approx(5.0, rel=1e-12) and limit == pytest.approx(5.0, rel=1e-9)
    assert math.isnan(sc.richardson(h, [1.0, 2.0, 1.5])[0])   # not monotone: no limit


def test_scene_rejects_viscous_law_and_derived_keys():
    with pytest.raises(SceneError, match="elastic bond"):
        load_scene("size_convergence", ["law.mu_k=1.0"])
    with pytest.raises(SceneError, match="packing.cells"):
        load_scene("size_convergence", ["packing.cells=[2, 2, 2]"])
    with pytest.raises(SceneError, match="run.diameters"):
        load_scene("size_convergence", ["run.diameters=[1e-3]"])


def _record(tmp_path, kind, taichi):
    scene = load_scene("size_convergence", [f'packing.kind="{kind}"'] + FAST)
    path = sc.run(scene, tmp_path / kind, progress=False, echo=None)
    ds = xr.open_dataset(path)
    for name, var in ds.variables.items():
        assert var.attrs.get("units") and var.attrs.get("long_name"), name
    return ds


def test_cubic_lattice_matches_k_m_at_all_resolutions(tmp_path, taichi):
    ds = _record(tmp_path, "cubic", taichi)
    assert list(ds["particles"].values) == [180, 648, 1728]
    k_m = 13600.0
    np.testing.assert_allclose(ds["modulus_analytic"], k_m, rtol=1e-12)
    assert np.all(ds["relative_error"].values < 5e-4), ds["relative_error"].values  # 1.1e-4
    assert np.all(np.abs(ds["loss_modulus"].values) < 5e-3 * k_m)


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"), reason="about 60 s: set TIBPM_SLOW=1 "
                    "(measured in results/size_convergence.md)")
def test_random_packing_converges_with_resolution(tmp_path, taichi):
    ds = _record(tmp_path, "random", taichi)
    assert list(ds["particles"].values) == [172, 666, 1688]
    assert np.all(np.isnan(ds["modulus_analytic"].values))
    change = np.abs(ds["modulus_change"].values)
    assert change[1] < change[0], change
    limit = float(ds["modulus_limit"])
    assert math.isfinite(limit) and 0 < limit < float(ds["modulus"][-1])
    assert math.isfinite(float(ds["modulus_limit_first_order"]))
    assert np.all(ds["bonds"].values > ds["particles"].values)
