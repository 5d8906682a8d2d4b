"""One bond under a prescribed strain history, through the scenes' own Taichi channel update.

:func:`bond_response` runs the ``update`` function that :meth:`BondLaw.make_channel_funcs`
returns (the very function the step kernel of :class:`tibpm.engine.Simulation` calls) over a
one-bond history field, serially over the strain increments. The strain is dimensionless, so
the channel's generalised strain increment is Δε and its generalised stress is the stress (Pa).

The compiled kernel is cached per law *shape* (law name and the static layout of its update:
history size, coefficient count, arm count, spring or not); the coefficients and the strain go
through a field and an ndarray, so a loop over parameter sets or Δt (a calibration, an error
table) compiles once per shape.

:func:`bond_creep_response` is the stress-controlled counterpart (a dead load on one bond:
each step's strain increment is solved from the same update, which is linear in Δε).

(No ``from __future__ import annotations`` here: Taichi reads the kernels' annotations.)
"""

import numpy as np

from tibpm.laws.base import BondLaw
from tibpm.laws.registry import make_law
from tibpm.laws.params import plain

_KERNELS: dict = {}


def _law_object(law, params, integrator) -> BondLaw:
    if isinstance(law, BondLaw):
        if params is not None:
            return type(law)(params, integrator if integrator else law.integrator)
        if integrator and integrator != law.integrator:
            return type(law)(law.params, integrator)
        return law
    return make_law(law, params, integrator or "exponential")


def _shape_key(law: BondLaw, n_coef: int):
    return (law.name, int(law.history_per_channel), int(n_coef),
            getattr(law, "n_arms", None), getattr(law, "has_spring", None))


def _channel_kernel(law: BondLaw, n_coef: int, stress_driven: bool = False):
    """(hist field, coef field, kernel(series ndarray, out ndarray, n)) for this law shape:
    strain-driven (out the stress, Pa) or, with ``stress_driven``, stress-driven (out the
    strain: each step solves the increment that brings the stress to the target; the update
    is linear in Δε, so two trial updates from the saved history give offset and slope)."""
    key = (("creep",) if stress_driven else ()) + _shape_key(law, n_coef)
    entry = _KERNELS.get(key)
    if entry is not None:
        return entry
    import taichi as ti

    hpc = max(1, law.history_per_channel)
    hist = ti.field(ti.f64, (1, hpc))
    saved = ti.field(ti.f64, hpc) if stress_driven else None
    coef = ti.field(ti.f64, max(1, n_coef))
    update, _stress = law.make_channel_funcs(hist, coef)

    @ti.func
    def save():
        for h in ti.static(range(hpc)):
            saved[h] = hist[0, h]

    @ti.func
    def restore():
        for h in ti.static(range(hpc)):
            hist[0, h] = saved[h]

    @ti.kernel
    def run(series: ti.types.ndarray(dtype=ti.f64, ndim=1),
            out: ti.types.ndarray(dtype=ti.f64, ndim=1), n: ti.i32):
        for h in range(hpc):
            hist[0, h] = 0.0
        ti.loop_config(serialize=True)
        for step in range(1, n):
            if ti.static(stress_driven):
                save()
                s0 = update(0, 0, 1, 0.0)
                restore()
                s1 = update(0, 0, 1, 1.0)
                restore()
                de = (series[step] - s0) / (s1 - s0)
                update(0, 0, 1, de)
                out[step] = out[step - 1] + de
            else:
                out[step] = update(0, 0, 1, series[step] - series[step - 1])

    entry = (hist, coef, run)
    _KERNELS[key] = entry
    return entry


def bond_response(law, params, strain, dt, integrator: str = "exponential") -> np.ndarray:
    """Stress history (Pa) of one bond channel under a prescribed strain history.

    law: a registered law name (see :func:`tibpm.laws.law_names`) with ``params``, or a
    :class:`BondLaw` (``params`` None to keep its own). strain: (n,) dimensionless strain, one
    value per step of ``dt`` (s); strain[0] is the reference (unstrained, zero history).
    integrator: ``"exponential"`` or ``"trapezoidal"``. Returns (n,) stress, out[0] = 0.

    Between two samples the update sees one increment Δε; the exponential update is exact for
    the piecewise-linear strain history the samples define, the trapezoidal one second-order.
    """
    return _run_channel(False, law, params, integrator, strain, "strain", dt)


def bond_creep_response(law, params, stress, dt, integrator: str = "exponential") -> np.ndarray:
    """Strain history of one bond channel whose stress is prescribed (a dead load).

    stress: (n,) Pa, one target per step of ``dt`` (stress[0], the unloaded start, is ignored).
    Each step solves the strain increment that brings the channel's stress exactly to the
    target, from the same Taichi ``update`` the scenes run (it is linear in Δε: two trial
    updates from the saved history give offset and slope). Returns (n,) strain, out[0] = 0.
    A constant stress σ₀ gives the law's discrete creep, ε ≈ σ₀ J(t).
    """
    return _run_channel(True, law, params, integrator, stress, "stress", dt)


def _run_channel(stress_driven: bool, law, params, integrator, series, what: str,
                 dt) -> np.ndarray:
    """One bond channel driven by ``series`` ((n,) ``what``, one value per step of ``dt`` s)
    (see :func:`_channel_kernel`); returns its (n,) output."""
    from tibpm.runtime import init_taichi, _state

    if not _state:
        init_taichi()
    obj = _law_object(law, params, integrator)
    values = np.ascontiguousarray(np.asarray(series, dtype=np.float64).ravel())
    if values.size == 0:
        return np.zeros(0)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} must be finite")
    dt = float(dt)
    if not (dt > 0.0 and np.isfinite(dt)):
        raise ValueError(f"dt = {plain(dt)!r}: must be a finite step > 0 s")
    c = np.asarray(obj.coefficients(dt), dtype=np.float64)
    hist, coef, run = _channel_kernel(obj, c.size, stress_driven)
    if c.size:
        coef.from_numpy(c)
    out = np.zeros(values.size, dtype=np.float64)
    run(values, out, int(values.size))
    return out
