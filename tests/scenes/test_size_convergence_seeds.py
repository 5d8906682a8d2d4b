"""size_convergence over seeds and by the static solve (``run.seeds``, ``run.method``).

Facts checked (static solves, no Taichi run): on the cubic lattice the static σ/ε is k_m to
1e-9 at every resolution (the closed form); on random packings each seed's σ/ε is kept, the
mean and its 95 % Student-t interval are those of the seeds' values (planted once: the row
taking the first seed's value in place of the mean fails here), the limit's interval is that
of the seeds' limits at the means' order, and the seeds differ; the summary prints ±; a seed
count on a cubic lattice is refused naming the value.
"""

import numpy as np
import pytest
import xarray as xr

from tibpm.analysis.ensembles import mean_interval
from tibpm.analysis.record_views import size_convergence_table
from tibpm.scenes import size_convergence as sc
from tibpm.scenes.loader import SceneError, load_scene

TINY = ['run.method="static"', "run.particles=[64,125,216]",
        "run.diameters=[1.0e-3,0.8e-3,0.667e-3]"]


def test_static_cubic_is_k_m(tmp_path):
    scene = load_scene("size_convergence", TINY + ['packing.kind="cubic"'])
    ds = xr.open_dataset(sc.run(scene, tmp_path, progress=False, echo=None))
    np.testing.assert_allclose(ds.modulus, 13600.0, rtol=1e-9)
    assert ds.attrs["method"] == "static"


def test_random_seeds_give_mean_interval_and_limit_interval(tmp_path):
    scene = load_scene("size_convergence", TINY + ["run.seeds=2"])
    ds = xr.open_dataset(sc.run(scene, tmp_path, progress=False, echo=None)).load()
    per = ds.modulus_per_seed.values
    assert per.shape == (3, 2) and np.all(np.std(per, axis=1) > 0)
    mean, half = mean_interval(per, axis=1)
    np.testing.assert_allclose(ds.modulus, mean, rtol=1e-12)
    np.testing.assert_allclose(ds.modulus_ci95, half, rtol=1e-12)
    p = float(ds.richardson_order)
    limits = [sc.limit_at_order(ds.diameter, per[:, k], p) for k in range(2)]
    np.testing.assert_allclose(ds.modulus_limit_per_seed, limits, rtol=1e-12)
    if np.isfinite(p):
        assert float(ds.modulus_limit) == pytest.approx(np.mean(limits), rel=1e-9)
        assert float(ds.modulus_limit_ci95) == pytest.approx(mean_interval(limits)[1],
                                                             rel=1e-12)
    assert f"± {half[0]:.3g}" in size_convergence_table(ds)


def test_seeds_on_a_cubic_lattice_are_refused():
    with pytest.raises(SceneError, match="run.seeds = 2"):
        load_scene("size_convergence", ['packing.kind="cubic"', "run.seeds=2"])
