"""Ensembles in ``tibpm sweep``: ``--seeds N`` or a ``packing.seed`` list.

Facts checked (no cluster: the plan and the join of task records written here):
- ``--seeds 3`` plans 3 tasks with packing.seed 0, 1, 2 (from the scene's seed), a list
  ``packing.seed=[4,7]`` those two, crossed with other axes, the seed the last dimension;
- fewer than 2 seeds, or both forms, is an error naming the value (the CLI exits 2);
- the joined record keeps each seed's value and adds X_mean and X_ci95 (the Student-t
  half-width over the seeds), and ``tibpm analyze``'s summary prints mean ± interval
  (planted once: with_ensemble returning the record unchanged fails here).
"""

import json

import numpy as np
import pytest
import xarray as xr

from tibpm.analysis.ensembles import mean_interval
from tibpm.analysis.record_views import summary
from tibpm.scenes.loader import SceneError
from tibpm.study.scene_sweep import join_records, plan_sweep, with_ensemble

RANDOM_SLAB = [("packing.kind", "random"), ("packing.box", [3e-3, 3e-3, 4e-3]),
               ("packing.solid_fraction", 0.5)]


def test_seeds_plan_one_task_per_seed_crossed_with_other_axes():
    _, axes, tasks = plan_sweep("oscillatory_shear", RANDOM_SLAB, [], seeds=3)
    assert [t.scene["packing"]["seed"] for t in tasks] == [0, 1, 2]
    assert axes[-1].dim == "packing_seed"
    _, axes, tasks = plan_sweep("oscillatory_shear", RANDOM_SLAB + ["packing.seed=[4,7]"],
                                ["bonds.lambda=1.05,1.1"])
    assert [(t.coords["bonds_lambda"], t.coords["packing_seed"]) for t in tasks] == [
        (1.05, 4), (1.05, 7), (1.1, 4), (1.1, 7)]


@pytest.mark.parametrize("kwargs, words", [
    ({"seeds": 1}, "--seeds 1"),
    ({"seeds": 2, "overrides": ["packing.seed=[1,2]"]}, "give one of the two"),
    ({}, "nothing to sweep")])
def test_bad_seed_requests_are_errors_naming_the_value(kwargs, words):
    with pytest.raises(SceneError, match=words):
        plan_sweep("oscillatory_shear", kwargs.pop("overrides", []) + RANDOM_SLAB, [],
                   **kwargs)


def test_cli_refuses_one_seed_with_exit_2(capsys):
    from tibpm.cli.main import main

    assert main(["sweep", "oscillatory_shear", "--seeds", "1", "--quiet"]) == 2
    assert "--seeds 1" in capsys.readouterr().err


def test_joined_record_holds_each_seed_and_its_interval(tmp_path):
    _, axes, tasks = plan_sweep("oscillatory_shear", RANDOM_SLAB, ["bonds.lambda=1.05,1.1"],
                                seeds=4)
    beta = {t.name: 0.3 + 0.01 * k for k, t in enumerate(tasks)}
    paths = {}
    for t in tasks:
        ds = xr.Dataset({"beta": ((), beta[t.name], {"units": "1", "long_name": "slab β"}),
                         "storage_modulus": ("omega", [beta[t.name] * 10.0],
                                             {"units": "Pa", "long_name": "G′"})},
                        coords={"omega": [1.0]})
        paths[t.name] = tmp_path / f"{t.name}.nc"
        ds.to_netcdf(paths[t.name])
    ds = with_ensemble(join_records(axes, tasks, paths), axes)
    ds.attrs["sweep_dimensions"] = json.dumps({a.dim: a.key for a in axes})
    assert ds.beta.dims == ("bonds_lambda", "packing_seed")
    np.testing.assert_allclose(ds.beta.values.ravel(), list(beta.values()))
    mean, half = mean_interval(np.array(list(beta.values())).reshape(2, 4), axis=1)
    np.testing.assert_allclose(ds.beta_mean, mean, rtol=1e-14)
    np.testing.assert_allclose(ds.beta_ci95, half, rtol=1e-14)
    assert ds.storage_modulus_ci95.dims == ("bonds_lambda", "omega")
    assert ds.storage_modulus_ci95.attrs["units"] == "Pa"
    text = summary(ds)
    assert "ensemble over 4 seeds" in text
    assert f"beta[bonds_lambda = 1.1] = {mean[1]:.6g} ± {half[1]:.3g} 1" in text
