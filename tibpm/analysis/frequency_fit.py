"""Fit a registered bond law to oscillatory data G′(ω), G″(ω) [Pa] at ω [rad/s], on the whole
data or on frequency sub-ranges (no Taichi).

The cost is Σ_i [(G'_model/G'_i − 1)² + (G''_model/G''_i − 1)²] over the m data points; RMSDs
are reported in % as sqrt(mean((G'_model/G' − 1)²)) · 100 (and the same for G'', and over both
together). Generalized Maxwell and Burgers are fitted by variable projection on Maxwell arms
(:mod:`tibpm.analysis.fit_arms`); every other registered law by the generic least-squares fit
of its closed-form G* (:mod:`tibpm.analysis.fit_generic`). The result and shared basics:
:mod:`tibpm.analysis.fit_common`.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable, Sequence

import numpy as np

from tibpm.analysis.fit_arms import fit_burgers, fit_maxwell
from tibpm.analysis.fit_common import CalibrationError, FitResult, _check_data
from tibpm.analysis.fit_generic import fit_law
from tibpm.laws import BurgersLaw, MaxwellLaw
from tibpm.laws.registry import law_class
from tibpm.laws.params import plain

__all__ = ["fit_data", "fitter_options", "fit_ranges", "split_ranges", "parse_ranges",
           "select_range"]

#: Keyword options each fitter takes. The laws with a specialised fitter (variable projection
#: on Maxwell arms) are looked up by class; every other registered law gets :func:`fit_law`.
_GENERIC_OPTIONS = ("n_starts", "seed")
_SPECIALISED = {
    MaxwellLaw: (fit_maxwell, ("arms", "fit_k_e", "max_arms", "auto_rtol", "auto_atol_pct",
                               "n_starts", "seed")),
    BurgersLaw: (fit_burgers, ("n_grid", "n_refine", "seed")),
}


def _fitter(law: str) -> tuple[Callable[..., FitResult], tuple[str, ...]]:
    """(fit(omega, G', G'', **options), option names) of the registered law ``law``."""
    try:
        cls = law_class(law)
    except ValueError as exc:
        raise CalibrationError(str(exc)) from None
    if cls in _SPECIALISED:
        return _SPECIALISED[cls]
    return (lambda w, gp, gpp, **kw: fit_law(law, w, gp, gpp, **kw)), _GENERIC_OPTIONS


def fitter_options(law: str) -> tuple[str, ...]:
    """The keyword options the fitter of the registered law ``law`` takes."""
    return _fitter(law)[1]


def fit_data(law: str, omega: Any, Gp: Any, Gpp: Any, **kwargs: Any) -> FitResult:
    """Fit the registered law ``law`` to G′, G″ [Pa] at ``omega`` [rad/s] (1-D, same length)
    with its fitter; of ``kwargs`` each fitter takes those it knows (:func:`fitter_options`)."""
    fit, options = _fitter(law)
    return fit(omega, Gp, Gpp, **{k: v for k, v in kwargs.items() if k in options})


def split_ranges(omega: Any, k: int) -> list[tuple[float, float]]:
    """Split the sorted data into ``k`` runs of consecutive points of nearly equal counts.

    Returns [(ω_first, ω_last), ...] [rad/s] of each run, like the seed's sub-range table.
    """
    w = np.sort(np.asarray(omega, dtype=float).ravel())
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise CalibrationError(f"split must be a positive integer, got {plain(k)!r}")
    if k > w.size:
        raise CalibrationError(f"cannot split {w.size} points into {k} ranges")
    return [(float(p[0]), float(p[-1])) for p in np.array_split(w, k)]


def parse_ranges(text: str) -> list[tuple[float, float]]:
    """Parse "0.6-1.9,2.7-8.1" (also "1e-1:2e0") into [(0.6, 1.9), (2.7, 8.1)] [rad/s]."""
    out = []
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            continue
        parts = re.split(r"(?<![eE])-|:|\.\.(?=\d)", item)
        parts = [p_ for p_ in parts if p_.strip()]
        try:
            lo, hi = (float(p_) for p_ in parts)
        except ValueError:
            raise CalibrationError(f"bad range {item!r}: expected LO-HI in rad/s, e.g. 0.6-1.9") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise CalibrationError(f"bad range {item!r}: need 0 <= LO < HI, finite")
        out.append((lo, hi))
    if not out:
        raise CalibrationError(f"no range in {text!r}: expected e.g. '0.6-1.9,2.7-8.1'")
    return out


def select_range(omega: Any, lo: float, hi: float, rtol: float = 1e-9) -> np.ndarray:
    """Boolean mask of the points with lo <= ω <= hi (inclusive, relative slack ``rtol``)."""
    w = np.asarray(omega, dtype=float)
    return (w >= lo * (1 - rtol)) & (w <= hi * (1 + rtol))


def fit_ranges(omega: Any, Gp: Any, Gpp: Any, law: str, ranges: Sequence[tuple[float, float]],
               **kwargs: Any) -> list[FitResult]:
    """Fit the registered law ``law`` separately on each (lo, hi) range [rad/s]."""
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    out = []
    for lo, hi in ranges:
        sel = select_range(w, lo, hi)
        if not np.any(sel):
            raise CalibrationError(f"no data point in the range {lo:g}-{hi:g} rad/s")
        try:
            out.append(fit_data(law, w[sel], gp[sel], gpp[sel], **kwargs))
        except CalibrationError as exc:
            raise CalibrationError(f"range {lo:g}-{hi:g} rad/s: {exc}") from None
    return out
