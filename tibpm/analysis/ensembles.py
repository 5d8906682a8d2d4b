"""Ensemble statistics over random packings (one result per seed): the mean and the 95 %
confidence interval of the mean, Student t with n − 1 degrees of freedom,
half-width = t₀.₉₇₅(n − 1) · s / √n (s the sample standard deviation over the seeds).

The sweep's joined record (``tibpm sweep --seeds N``) and the ``size_convergence`` scene keep
each seed's result and add, for every measured float variable ``X`` over the seed dimension,
``X_mean`` and ``X_ci95`` (the half-width; same units as ``X``).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

SEED_DIM = "packing_seed"     # the seed dimension of a joined sweep record
LEVEL = 0.95


def t_quantile(dof: int, level: float = LEVEL) -> float:
    """Two-sided Student t quantile t_{(1+level)/2}(dof); NaN for dof < 1."""
    if dof < 1:
        return float("nan")
    from scipy.stats import t

    return float(t.ppf(0.5 * (1.0 + level), dof))


def mean_interval(values, axis: int = 0, level: float = LEVEL):
    """(mean, half-width of the ``level`` confidence interval of the mean) of ``values``
    along ``axis`` (Student t over the n entries; NaN entries are left out; half-width NaN
    where fewer than 2 remain)."""
    v = np.asarray(values, float)
    n = np.sum(np.isfinite(v), axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)      # fewer than 2 seeds: NaN
        mean = np.nanmean(v, axis=axis) if v.size else np.full(np.shape(n), np.nan)
        std = np.nanstd(v, axis=axis, ddof=1) if v.size else np.full(np.shape(n), np.nan)
        tq = np.vectorize(lambda k: t_quantile(int(k) - 1, level), otypes=[float])(n)
        half = np.where(n >= 2, tq * std / np.sqrt(np.maximum(n, 1)), np.nan)
    if np.ndim(mean) == 0:
        return float(mean), float(half)
    return mean, half


def add_ensemble_statistics(ds, dim: str = SEED_DIM, level: float = LEVEL):
    """``ds`` with ``X_mean`` and ``X_ci95`` for every float data variable ``X`` that has the
    dimension ``dim`` (units and long_name from ``X``); ``ensemble_dimension`` and
    ``ensemble_size`` attributes say over what."""
    import xarray as xr

    n = ds.sizes[dim]
    pct = f"{level * 100:g} %"
    new = {}
    for name, var in ds.data_vars.items():
        if dim not in var.dims or not np.issubdtype(var.dtype, np.floating) \
                or name.endswith(("_mean", "_ci95")):
            continue
        what = var.attrs.get("long_name", name)
        units = var.attrs.get("units", "1")
        mean, half = mean_interval(var.values, var.get_axis_num(dim), level)
        dims = tuple(d for d in var.dims if d != dim)
        new[f"{name}_mean"] = xr.Variable(dims, np.asarray(mean), {
            "units": units, "long_name": f"mean over {n} seeds of: {what}"})
        new[f"{name}_ci95"] = xr.Variable(dims, np.asarray(half), {
            "units": units, "long_name": f"half-width of the {pct} confidence interval of the "
                                         f"mean over {n} seeds (Student t, {n - 1} dof) of: "
                                         f"{what}"})
    ds = ds.assign(new)
    ds.attrs.update(ensemble_dimension=dim, ensemble_size=n, ensemble_level=level)
    return ds


def interval_text(mean: float, half: float, fmt: str = ".6g") -> str:
    """``mean ± half`` (``mean`` alone when the half-width is undefined)."""
    if not math.isfinite(half):
        return format(mean, fmt)
    return f"{format(mean, fmt)} ± {format(half, '.3g')}"


def ensemble_lines(ds, max_entries: int = 12) -> list[str]:
    """Text lines of a record's ensemble statistics (``X_mean ± X_ci95``, one line per
    variable and entry; at most ``max_entries`` entries a variable); [] without them."""
    dim = ds.attrs.get("ensemble_dimension")
    if not dim:
        return []
    lines = [f"ensemble over {ds.attrs.get('ensemble_size', '?')} seeds ({dim}): mean ± "
             f"{float(ds.attrs.get('ensemble_level', LEVEL)) * 100:g} % interval (Student t)"]
    for name in ds.data_vars:
        if not name.endswith("_mean") or f"{name[:-5]}_ci95" not in ds:
            continue
        mean, half = ds[name], ds[f"{name[:-5]}_ci95"]
        units = mean.attrs.get("units", "")
        for k, idx in enumerate(np.ndindex(mean.shape)):
            if k == max_entries:
                lines.append(f"  {name[:-5]}: … ({mean.size - max_entries} more)")
                break
            where = ", ".join(f"{d} = {_coord(ds, d, i)}" for d, i in zip(mean.dims, idx))
            label = f"{name[:-5]}[{where}]" if where else name[:-5]
            text = interval_text(float(mean.values[idx]), float(half.values[idx]))
            lines.append(f"  {label} = {text} {units}")
    return lines


def _coord(ds, dim: str, i: int) -> str:
    if dim in ds.coords:
        v = ds[dim].values[i]
        return f"{float(v):g}" if np.issubdtype(np.asarray(v).dtype, np.number) else str(v)
    return str(i)
