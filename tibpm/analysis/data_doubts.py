"""Doubts about rheometer data and about a fit, said before anyone trusts the result (no Taichi).

:func:`data_doubts` names the rows of repeated frequencies, data that hold one frequency only,
and what a reader assumed (a headerless table read as rad/s and Pa). :func:`fit_doubt` flags a
fit whose RMSD is above :data:`RMSD_DOUBT_PCT`: the law does not describe those data.
"""

from __future__ import annotations

import numpy as np

#: a fit whose overall RMSD [%] exceeds this is reported as doubtful
RMSD_DOUBT_PCT = 10.0
#: relative tolerance below which two frequencies count as the same
SAME_OMEGA_RTOL = 1e-9
#: relative tolerance below which two times count as the same
SAME_TIME_RTOL = 1e-9


def data_doubts(data) -> list[str]:
    """Warnings about ``data`` (a :class:`tibpm.analysis.rheodata.RheoData`), each naming the
    file and the rows (``meta["rows"]``: where each row came from)."""
    w = np.asarray(data.omega, float)
    rows = list(data.meta.get("rows") or [f"row {n + 1}" for n in range(w.size)])
    out = []
    if data.meta.get("assumed"):
        out.append(str(data.meta["assumed"]))
    if w.size == 0:
        return out
    groups = np.concatenate([[0], np.cumsum(np.diff(w) > SAME_OMEGA_RTOL * w[1:])])
    if groups[-1] == 0 and w.size > 1:
        out.append(f"{data.source}: all {w.size} points are at one frequency, omega = "
                   f"{w[0]:g} rad/s: a fit cannot tell relaxation times apart")
        return out
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        if idx.size > 1:
            out.append(f"{data.source}: omega = {w[idx[0]]:g} rad/s appears {idx.size} times "
                       f"({', '.join(rows[n] for n in idx)}); repeated points weigh more "
                       "in the fit")
    return out


def fit_doubt(result, label: str = "fit") -> str | None:
    """A warning when ``result`` (a :class:`tibpm.analysis.fit_common.FitResult`) fits badly."""
    if not result.rmsd_pct > RMSD_DOUBT_PCT:
        return None
    return (f"{label}: RMSD {result.rmsd_pct:.3g} % (G' {result.rmsd_storage_pct:.3g} %, "
            f"G'' {result.rmsd_loss_pct:.3g} %) is above {RMSD_DOUBT_PCT:g} %: the "
            f"{result.law} law does not describe these data over omega "
            f"{result.omega_range[0]:.4g}-{result.omega_range[1]:.4g} rad/s; try "
            "--law maxwell with more arms, or a narrower --omega-min/--omega-max range")


def time_doubts(data) -> list[str]:
    """Warnings about time-domain ``data`` (a :class:`tibpm.analysis.time_domain.TimeData`,
    sorted by time, ``meta["lines"]``: the file's line of each row): rows out of time order
    (sorted before the fit) and repeated times, each naming the lines."""
    t = np.asarray(data.time, float)
    lines = list(data.meta.get("lines") or range(1, t.size + 1))
    out = []
    back = [lines[n + 1] for n in range(t.size - 1) if lines[n + 1] < lines[n]]
    if back:
        out.append(f"{data.source}: times do not increase down the file (line(s) "
                   f"{', '.join(map(str, back[:8]))}{' ...' if len(back) > 8 else ''}); the "
                   "rows are sorted by time before the fit")
    same = np.flatnonzero(np.diff(t) <= SAME_TIME_RTOL * np.abs(t[1:]))
    if same.size:
        pairs = ", ".join(f"{lines[n]} and {lines[n + 1]} (t = {t[n]:g} s)" for n in same[:8])
        out.append(f"{data.source}: repeated times at lines {pairs}; repeated points weigh "
                   "more in the fit")
    return out
