"""A least-squares fit of any registered law's closed-form G*(ω) to G'(ω), G''(ω) (no Taichi).

The law supplies everything: its parameter vector (:meth:`BondLaw.to_vector` /
:meth:`BondLaw.from_vector`), its bounds (every parameter is > 0, so the fit runs in log
parameters: positivity by construction; a parameter that may be 0 can only approach it), its
starting point (:meth:`BondLaw.fit_start`) and its closed-form G* (:meth:`BondLaw.complex_modulus`).
The cost is the seed's relative one (see :mod:`tibpm.analysis.fit_common`), minimised by
``scipy.optimize.least_squares`` (trust-region reflective, bounds ±60 in log around the start)
from the start, from the start with every viscosity scaled by 10^±1 and 10^±2 (the law's time
scales against the data's), and from ``n_starts`` seeded random perturbations; the best wins.
Standard errors come from the Jacobian in log parameters at the solution.
"""

from __future__ import annotations

import time
from typing import Any, Mapping

import numpy as np
from scipy.optimize import least_squares

from tibpm.analysis.fit_common import (CalibrationError, FitResult, _check_data, _cov_se,
                                       _need_points, residuals, rmsd_pct)
from tibpm.laws.registry import law_class

_LOG_SPAN = 60.0           # the search box: start · e^{±60} per parameter
_VISCOSITY_SCALES = (1.0, 0.1, 10.0, 0.01, 100.0)


def fit_law(law: str, omega: Any, Gp: Any, Gpp: Any, *, like: Mapping[str, Any] | None = None,
            n_starts: int = 8, seed: int = 0) -> FitResult:
    """Fit the registered law ``law`` to G'(ω), G''(ω).

    omega : (m,) [rad/s]; Gp, Gpp : (m,) [Pa]. like : parameters giving the lengths of list
    parameters (default one entry each). n_starts : random starts besides the deterministic
    ones (``seed`` seeds them). Returns a :class:`FitResult` (params valid for the law).
    Raises CalibrationError for bad data or fewer points than parameters.
    """
    t0 = time.perf_counter()
    cls = law_class(law)
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    start = cls.fit_start(w, gp, gpp, like)
    x0 = np.log(cls.to_vector(start))
    _need_points(w.size, x0.size, f"a {law} law")
    viscous = np.array([u == "Pa·s" for u in cls.units(start)])

    def params_of(x):
        return cls.from_vector(np.exp(x), start)

    def fun(x):
        return residuals(law, params_of(x), w, gp, gpp)

    lo, hi = x0 - _LOG_SPAN, x0 + _LOG_SPAN
    starts = [x0 + np.where(viscous, np.log(s), 0.0) for s in _VISCOSITY_SCALES]
    rng = np.random.default_rng(seed)
    starts += [x0 + rng.normal(0.0, 2.0, x0.size) for _ in range(max(int(n_starts), 0))]
    best = None
    for s in starts:
        try:
            sol = least_squares(fun, np.clip(s, lo + 1e-9, hi - 1e-9), bounds=(lo, hi),
                                method="trf", x_scale=1.0, xtol=1e-12, ftol=1e-14, gtol=1e-12,
                                max_nfev=200 * (x0.size + 1))
        except (ValueError, np.linalg.LinAlgError):  # a start outside the law's domain
            continue
        if best is None or sol.cost < best.cost * (1 - 1e-12):
            best = sol
    if best is None:
        raise CalibrationError(f"no start of the {law} fit gave a finite residual")
    params = cls.check_params(params_of(best.x))
    r = residuals(law, params, w, gp, gpp)
    se = _cov_se(best.jac, r)
    std = cls.from_vector(np.exp(best.x) * se, start)
    rel = cls.from_vector(se, start)
    flags = []
    names = [f"{p.name}[{i}]" if p.vector else p.name for p in cls.parameters
             for i in range(len(start[p.name]) if p.vector else 1)]
    for name, s_i, x_i, l_i, h_i in zip(names, se, best.x, lo, hi):
        if np.isfinite(s_i) and s_i > 0.5:
            flags.append(f"{name}: relative standard error {s_i:.2g}: poorly determined by the data")
        if min(x_i - l_i, h_i - x_i) < 1e-6:
            flags.append(f"{name}: at the search bound (start · e^±{_LOG_SPAN:g})")
    if 2 * w.size <= x0.size:
        flags.append("no residual degrees of freedom: standard errors undefined")
    rs, rl, ro = rmsd_pct(r)
    return FitResult(law, params, rs, rl, ro, float(r @ r), std, rel, flags, w, gp, gpp,
                     n_starts=len(starts), elapsed_s=time.perf_counter() - t0)
