"""Ensemble statistics over seeds (tibpm.analysis.ensembles).

Facts checked: the 95 % interval of the mean is Student t with n − 1 degrees of freedom on the
sample standard deviation (known values: n = 5 and n = 2, the tabulated t quantiles; planted
once: ddof = 0 in place of 1, and the normal 1.96 in place of t: each fails here); NaN entries
are left out; X_mean and X_ci95 are added per float variable with the dimension, units and
long_name kept; the summary prints ``mean ± half-width``.
"""

import numpy as np
import pytest
import xarray as xr

from tibpm.analysis.ensembles import add_ensemble_statistics, ensemble_lines, mean_interval

T975_4 = 2.7764451051977987      # Student t, 97.5 % quantile, 4 dof (tables)
T975_1 = 12.706204736174707      # 1 dof


def test_interval_is_student_t_on_known_values():
    mean, half = mean_interval([1.0, 2.0, 3.0, 4.0, 5.0])
    assert mean == pytest.approx(3.0, rel=1e-15)
    assert half == pytest.approx(T975_4 * np.sqrt(2.5) / np.sqrt(5), rel=1e-12)   # 1.96324
    mean, half = mean_interval([0.0, 2.0])
    assert (mean, half) == pytest.approx((1.0, T975_1), rel=1e-12)
    assert np.isnan(mean_interval([4.0])[1])


def test_interval_along_an_axis_leaves_nan_out():
    v = np.array([[1.0, 0.0], [2.0, 2.0], [3.0, np.nan], [4.0, np.nan], [5.0, np.nan]])
    mean, half = mean_interval(v, axis=0)
    np.testing.assert_allclose(mean, [3.0, 1.0], rtol=1e-14)
    np.testing.assert_allclose(half, [T975_4 * np.sqrt(2.5) / np.sqrt(5), T975_1], rtol=1e-12)


def test_record_gets_mean_and_interval_with_units_and_summary_prints_them():
    seeds = [0, 1, 2, 3, 4]
    ds = xr.Dataset({
        "beta": ("packing_seed", [1.0, 2.0, 3.0, 4.0, 5.0], {"units": "1",
                                                             "long_name": "slab factor"}),
        "storage": (("packing_seed", "omega"), np.outer(np.arange(1.0, 6.0), [10.0, 20.0]),
                    {"units": "Pa", "long_name": "G'"}),
        "bonds": ("packing_seed", [7, 8, 9, 7, 8], {"units": "1"}),
    }, coords={"packing_seed": seeds, "omega": [1.0, 10.0]})
    out = add_ensemble_statistics(ds)
    assert "bonds_mean" not in out            # integers are counts, not measurements
    assert float(out.beta_mean) == pytest.approx(3.0, rel=1e-12)
    assert float(out.beta_ci95) == pytest.approx(1.963243, rel=1e-6)   # bound: a 7-digit constant
    assert out.storage_ci95.dims == ("omega",)
    # bound: 7-digit constants (measured 8.2e-8, their rounding)
    np.testing.assert_allclose(out.storage_ci95, [19.63243, 39.26486], rtol=1e-6)
    assert out.storage_mean.attrs["units"] == "Pa"
    assert "95 %" in out.storage_ci95.attrs["long_name"] and "G'" in out.storage_ci95.attrs[
        "long_name"]
    text = "\n".join(ensemble_lines(out))
    assert "beta = 3 ± 1.96 1" in text and "storage[omega = 10] = 60 ± 39.3 Pa" in text
