"""Fits by Maxwell arms (no Taichi): the generalized Maxwell and Burgers fitters of
``tibpm calibrate``.

Generalized Maxwell (``fit_maxwell``), by variable projection: for fixed relaxation times τ_i
the moduli are linear in k_i and k_e, so these are solved exactly by non-negative least squares
(``scipy.optimize.nnls``) on the relative residual, and only log τ_i is optimised
(``scipy.optimize.least_squares``, Kaufman's Jacobian).  Starts: the clusters of a dense-grid
NNLS relaxation spectrum, log-uniform times, the previous arm count's solution with one time
inserted, and seeded random starts; the best local solution wins.  Positivity holds by
construction (τ = exp(θ), k ≥ 0 from NNLS; arms that come out as k_i = 0 are dropped, and
k_e may come out as exactly 0).

Burgers (``fit_burgers``): a Burgers body is exactly two Maxwell arms with k_e = 0, so the same
projection is used with a global stage that is a full grid over the two log τ, refined locally
and mapped back with ``maxwell_to_burgers``.

Standard errors come from the Jacobian of the residual in log parameters at the solution
(σ² = RSS/(2m − p)); arms whose τ lies outside the data's [1/ω_max, 1/ω_min] are flagged.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from scipy.optimize import least_squares, nnls

from tibpm.analysis.fit_common import (CalibrationError, FitResult, _check_data, _cov_se,
                                       _need_points, residuals, rmsd_pct)
from tibpm.analysis.viscoelastic import complex_modulus, maxwell_to_burgers
from tibpm.laws import BurgersLaw, MaxwellLaw
from tibpm.laws.registry import check_params
from tibpm.laws.params import plain

MAX_ARMS = 8


# --------------------------------------------------------------------------- maxwell


class _Projection:
    """Variable projection of the maxwell fit: for log τ (N,), the NNLS-optimal k (N,), k_e."""

    def __init__(self, w: np.ndarray, gp: np.ndarray, gpp: np.ndarray, fit_k_e: bool):
        self.w, self.gp, self.gpp, self.fit_k_e = w, gp, gpp, fit_k_e
        self.m = w.size
        self.b = np.ones(2 * self.m)
        self._key: bytes | None = None
        self.n_eval = 0

    def design(self, theta: np.ndarray):
        x = self.w[:, None] * np.exp(theta)[None, :]
        d = 1.0 + x * x
        a, bb = x * x / d, x / d
        da, db = 2 * x * x / d ** 2, x * (1 - x * x) / d ** 2  # d/dlog tau
        top, bot = a / self.gp[:, None], bb / self.gpp[:, None]
        mat = np.vstack([top, bot])
        dmat = np.vstack([da / self.gp[:, None], db / self.gpp[:, None]])
        if self.fit_k_e:
            mat = np.hstack([mat, np.concatenate([1.0 / self.gp, np.zeros(self.m)])[:, None]])
        return mat, dmat

    def solve(self, theta: np.ndarray):
        theta = np.asarray(theta, dtype=float)
        key = theta.tobytes()
        if key != self._key:
            self.n_eval += 1
            mat, dmat = self.design(theta)
            scale = np.linalg.norm(mat, axis=0)
            scale[scale == 0] = 1.0
            cs, _ = nnls(mat / scale, self.b, maxiter=50 * mat.shape[1])
            c = cs / scale
            r = mat @ c - self.b
            self._key, self._cache = key, (mat, dmat, c, r, scale)
        return self._cache

    def fun(self, theta):
        return self.solve(theta)[3]

    def jac(self, theta):
        mat, dmat, c, r, scale = self.solve(theta)
        n = theta.size
        act = c > 0
        jd = dmat * c[None, :n]  # column j: dM_j/dlog tau_j * k_j
        ms = (mat / scale)[:, act]
        if ms.shape[1]:
            q, _ = np.linalg.qr(ms)
            jd = jd - q @ (q.T @ jd)
        return jd

    def cost(self, theta) -> float:
        r = self.fun(theta)
        return float(r @ r)


def _spectrum_start(proj: _Projection, n: int, lo: float, hi: float) -> np.ndarray:
    """Start times from a dense-grid NNLS relaxation spectrum: N cluster centres (log τ)."""
    grid = np.linspace(lo, hi, max(int(round((hi - lo) / math.log(10) * 8)), 2 * n + 2))
    _, _, c, _, _ = proj.solve(grid)
    k = c[: grid.size]
    act = np.flatnonzero(k > 0)
    clusters: list[list[int]] = []
    for i in act:
        if clusters and i - clusters[-1][-1] <= 1:
            clusters[-1].append(i)
        else:
            clusters.append([int(i)])
    # weight: contribution of the arm to the moduli, k_i (a G-scale weight)
    cent = [(float(np.sum(k[cl] * grid[cl]) / np.sum(k[cl])), float(np.sum(k[cl]))) for cl in clusters]
    while len(cent) > n:  # merge the closest pair
        j = int(np.argmin(np.diff([c_[0] for c_ in cent])))
        (t1, w1), (t2, w2) = cent[j], cent[j + 1]
        cent[j: j + 2] = [((t1 * w1 + t2 * w2) / (w1 + w2), w1 + w2)]
    t = [c_[0] for c_ in cent]
    while len(t) < n:  # split the widest gap (including the ends of the range)
        pts = sorted([lo] + t + [hi])
        g = int(np.argmax(np.diff(pts)))
        t.append(0.5 * (pts[g] + pts[g + 1]))
    return np.sort(np.array(t))


def _local(proj: _Projection, theta0: np.ndarray, lo: float, hi: float) -> np.ndarray:
    theta0 = np.clip(np.sort(theta0), lo + 1e-9, hi - 1e-9)
    try:
        sol = least_squares(proj.fun, theta0, jac=proj.jac, bounds=(lo, hi), method="trf",
                            x_scale=1.0, xtol=1e-12, ftol=1e-14, gtol=1e-12, max_nfev=200)
        return sol.x
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - defensive
        return theta0


def _maxwell_fixed(proj: _Projection, n: int, lo: float, hi: float, rng: np.random.Generator,
                   n_starts: int, prev: np.ndarray | None, data_lo: float, data_hi: float):
    starts = [_spectrum_start(proj, n, lo, hi)]
    if n == 1:
        starts.append(np.array([0.5 * (data_lo + data_hi)]))
    else:
        starts.append(np.linspace(data_lo, data_hi, n))
    if prev is not None and prev.size == n - 1:
        pts = np.concatenate([[data_lo - 1.0], np.sort(prev), [data_hi + 1.0]])
        for g in range(pts.size - 1):
            starts.append(np.sort(np.append(prev, 0.5 * (pts[g] + pts[g + 1]))))
    for _ in range(n_starts):
        starts.append(np.sort(rng.uniform(data_lo - 1.0, data_hi + 1.0, n)))
    best, best_cost = None, np.inf
    for s in starts:
        th = _local(proj, s, lo, hi)
        cst = proj.cost(th)
        if cst < best_cost * (1 - 1e-12):
            best, best_cost = th, cst
    return best, best_cost, len(starts)


def _maxwell_jacobian(params: dict, w, gp, gpp) -> np.ndarray:
    """d residual / d (log k_1..N, log mu_1..N, k_e): shape (2m, 2N+1)."""
    k = np.asarray(params["k"])
    tau = np.asarray(params["mu"]) / k
    x = w[:, None] * tau[None, :]
    d = 1 + x * x
    a, b = x * x / d, x / d
    da, db = 2 * x * x / d ** 2, x * (1 - x * x) / d ** 2
    # at fixed tau: d/dlog k = k*A ; at fixed k: d/dlog tau = k*dA ; (log k, log mu) basis:
    # d/dlog k|mu = d/dlog k|tau - d/dlog tau|k ; d/dlog mu|k = d/dlog tau|k
    jk = np.vstack([(k * (a - da)) / gp[:, None], (k * (b - db)) / gpp[:, None]])
    jmu = np.vstack([(k * da) / gp[:, None], (k * db) / gpp[:, None]])
    je = np.concatenate([1.0 / gp, np.zeros_like(gpp)])[:, None]
    return np.hstack([jk, jmu, je])


def _finish_maxwell(theta: np.ndarray, proj: _Projection, data_lo_w: float, data_hi_w: float,
                    t_lo: float, t_hi: float) -> tuple[dict, list[str], list[list[str]], dict, dict]:
    _, _, c, _, _ = proj.solve(theta)
    n = theta.size
    tau = np.exp(theta)
    k = c[:n]
    k_e = float(c[n]) if proj.fit_k_e else 0.0
    # an arm whose largest contribution to any data point is below 1e-9 of the datum is null
    mat, _, _, _, _ = proj.solve(theta)
    contrib = np.max(np.abs(mat[:, :n] * k[None, :]), axis=0) if n else np.zeros(0)
    keep = (k > 0) & (contrib > 1e-9)
    flags: list[str] = []
    if not np.all(keep):
        flags.append(f"{int(np.sum(~keep))} of {n} arms came out with k = 0 (or a contribution "
                     "below 1e-9 of the data) and were dropped")
    order = np.argsort(-tau[keep])  # slowest arm first
    kk, tt = k[keep][order], tau[keep][order]
    params = check_params(MaxwellLaw.name, {"k": kk.tolist(), "mu": (kk * tt).tolist(), "k_e": k_e})
    w, gp, gpp = proj.w, proj.gp, proj.gpp
    r = residuals(MaxwellLaw.name, params, w, gp, gpp)
    jac = _maxwell_jacobian(params, w, gp, gpp)
    if not proj.fit_k_e:
        jac = jac[:, :-1]
    se = _cov_se(jac, r)
    na = kk.size
    se_k = (kk * se[:na]).tolist()
    se_mu = (kk * tt * se[na: 2 * na]).tolist()
    se_ke = float(se[2 * na]) if proj.fit_k_e else 0.0
    std = {"k": se_k, "mu": se_mu, "k_e": se_ke}
    rel = {"k": se[:na].tolist(), "mu": se[na: 2 * na].tolist(),
           "k_e": (se_ke / k_e if k_e > 0 else (math.inf if se_ke > 0 else 0.0))}
    arm_flags: list[list[str]] = []
    t_min, t_max = 1.0 / data_hi_w, 1.0 / data_lo_w
    for i in range(na):
        fl = []
        if tt[i] < t_min:
            fl.append("tau_below_data")
            flags.append(f"arm {i + 1}: tau = {tt[i]:.3g} s < 1/omega_max = {t_min:.3g} s: a dashpot "
                         f"over the data; mu = {kk[i] * tt[i]:.4g} Pa s is determined, k is not well")
        elif tt[i] > t_max:
            fl.append("tau_above_data")
            flags.append(f"arm {i + 1}: tau = {tt[i]:.3g} s > 1/omega_min = {t_max:.3g} s: a spring "
                         f"over the data; k = {kk[i]:.4g} Pa is determined, mu is not well")
        if not (np.isfinite(se[i]) and np.isfinite(se[na + i])) or max(se[i], se[na + i]) > 0.5:
            fl.append("poorly_determined")
            flags.append(f"arm {i + 1}: relative standard error of k {se[i]:.2g}, of mu "
                         f"{se[na + i]:.2g}: poorly determined by the data")
        if theta.size and (math.isclose(math.log(tt[i]), t_lo, abs_tol=1e-6)
                           or math.isclose(math.log(tt[i]), t_hi, abs_tol=1e-6)):
            fl.append("tau_at_bound")
            flags.append(f"arm {i + 1}: tau = {tt[i]:.3g} s sits at the search bound")
        arm_flags.append(fl)
    if proj.fit_k_e and k_e == 0.0:
        flags.append("k_e = 0 (at its bound: the data show no equilibrium modulus)")
    if 2 * w.size - (2 * na + int(proj.fit_k_e)) <= 0:
        flags.append("no residual degrees of freedom: standard errors undefined")
    return params, flags, arm_flags, std, rel


def _bounds(w: np.ndarray) -> tuple[float, float, float, float]:
    """(search lo, hi, data lo, hi) in log tau."""
    data_lo, data_hi = -math.log(w.max()), -math.log(w.min())
    return data_lo - 3 * math.log(10), data_hi + 3 * math.log(10), data_lo, data_hi


def fit_maxwell(omega: Any, Gp: Any, Gpp: Any, arms: int | str = 4, *, fit_k_e: bool = True,
                max_arms: int = MAX_ARMS, auto_rtol: float = 0.1, auto_atol_pct: float = 0.02,
                n_starts: int = 8, seed: int = 0) -> FitResult:
    """Fit a generalized Maxwell law (N arms + k_e) to G'(ω), G''(ω).

    Parameters
    ----------
    omega : (m,) angular frequencies [rad/s]; Gp, Gpp : (m,) storage and loss moduli [Pa].
    arms : the number of arms N >= 1, or "auto": the smallest N (up to ``max_arms``) whose
        overall RMSD is within max(auto_atol_pct, auto_rtol · RMSD(N+1)) of N+1's.
    fit_k_e : fit the parallel spring k_e >= 0 (else k_e = 0).
    n_starts : random starts added to the deterministic ones; ``seed`` seeds them.

    Returns
    -------
    FitResult (law "maxwell"; arms that come out with k_i = 0 are dropped and flagged).

    Raises
    ------
    CalibrationError when the data are not finite and positive, or m < 2N + 1 points.
    """
    t0 = time.perf_counter()
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    m = w.size
    p_e = int(bool(fit_k_e))
    proj = _Projection(w, gp, gpp, bool(fit_k_e))
    lo, hi, dlo, dhi = _bounds(w)
    rng = np.random.default_rng(seed)
    total_starts = 0
    if isinstance(arms, str):
        if arms != "auto":
            raise CalibrationError(f"arms must be a positive integer or 'auto', got "
                                   f"{plain(arms)!r}")
        max_n = min(int(max_arms), (m - p_e) // 2)
        if max_n < 1:
            _need_points(m, 2 + p_e, "a 1-arm maxwell law")
        table, sols = [], {}
        prev = None
        chosen = None
        for n in range(1, max_n + 1):
            th, cst, ns = _maxwell_fixed(proj, n, lo, hi, rng, n_starts, prev, dlo, dhi)
            total_starts += ns
            sols[n] = th
            rm = rmsd_pct(proj.fun(th))[2]
            table.append({"arms": n, "rmsd_pct": rm})
            prev = th
            if n >= 2:
                r_prev, r_now = table[-2]["rmsd_pct"], rm
                if r_prev - r_now <= max(auto_atol_pct, auto_rtol * r_now):
                    chosen = n - 1
                    break
        if chosen is None:
            chosen = max_n
        theta = sols[chosen]
        auto = table
    else:
        if isinstance(arms, bool) or not isinstance(arms, (int, np.integer)) or arms < 1:
            raise CalibrationError(f"arms must be a positive integer or 'auto', got "
                                   f"{plain(arms)!r}")
        n = int(arms)
        _need_points(m, 2 * n + p_e, f"a {n}-arm maxwell law{' with k_e' if fit_k_e else ''}")
        theta, _, total_starts = _maxwell_fixed(proj, n, lo, hi, rng, n_starts, None, dlo, dhi)
        auto = None
    params, flags, arm_flags, std, rel = _finish_maxwell(theta, proj, w.min(), w.max(), lo, hi)
    if auto is not None:
        flags.insert(0, f"arms = auto chose {len(params['k'])} arm(s) (RMSD by arm count: "
                        + ", ".join(f"{t['arms']}: {t['rmsd_pct']:.3g} %" for t in auto) + ")")
        if chosen == max_n and len(auto) == max_n:
            flags.insert(1, f"arms = auto stopped at the limit of {max_n} arm(s) "
                            "(max_arms or the number of points)")
    r = residuals(MaxwellLaw.name, params, w, gp, gpp)
    rs, rl, ro = rmsd_pct(r)
    return FitResult(MaxwellLaw.name, params, rs, rl, ro, float(r @ r), std, rel, flags, w, gp, gpp,
                     arm_flags=arm_flags, auto=auto, n_starts=total_starts,
                     elapsed_s=time.perf_counter() - t0, arms=len(params["k"]))


# --------------------------------------------------------------------------- burgers


def _burgers_jacobian(p: dict, w, gp, gpp) -> np.ndarray:
    """d residual / d (log k_m, log mu_m, log k_k, log mu_k): shape (2m, 4)."""
    g = complex_modulus(BurgersLaw.name, p, w)
    kk = p["k_k"] + 1j * w * p["mu_k"]
    dj = [np.full(w.shape, -1.0 / p["k_m"], dtype=complex),
          1j / (w * p["mu_m"]),
          -p["k_k"] / kk ** 2,
          -1j * w * p["mu_k"] / kk ** 2]
    cols = []
    for d in dj:
        dg = -g * g * d
        cols.append(np.concatenate([dg.real / gp, dg.imag / gpp]))
    return np.column_stack(cols)


def fit_burgers(omega: Any, Gp: Any, Gpp: Any, *, n_grid: int = 36, n_refine: int = 4,
                seed: int = 0) -> FitResult:
    """Fit a Burgers law (k_m, μ_m, k_k, μ_k) to G'(ω), G''(ω).

    The Burgers body is fitted as its exact equivalent, two Maxwell arms with k_e = 0: a full
    ``n_grid`` x ``n_grid`` grid over the two log τ (from 10⁻³/ω_max to 10³/ω_min) is the global
    stage, the ``n_refine`` best distinct grid cells are refined locally, and the best result
    is mapped back with ``maxwell_to_burgers``.  If the best fit is a single Maxwell element the
    Burgers limit μ_k = inf (rigid Kelvin element, k_k = k_m nominal) is returned and flagged.

    omega : (m,) [rad/s]; Gp, Gpp : (m,) [Pa].  Needs m >= 4.  ``seed`` is unused (the global
    stage is deterministic) and kept for symmetry with ``fit_maxwell``.
    """
    t0 = time.perf_counter()
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    _need_points(w.size, 4, "a burgers law")
    proj = _Projection(w, gp, gpp, fit_k_e=False)
    lo, hi, dlo, dhi = _bounds(w)
    grid = np.linspace(lo, hi, n_grid)
    cand = []
    for i in range(n_grid):
        for j in range(i + 1, n_grid):
            th = np.array([grid[i], grid[j]])
            cand.append((proj.cost(th), i, j))
    cand.sort()
    chosen: list[tuple[int, int]] = []
    for _, i, j in cand:
        if all(abs(i - a) + abs(j - b) > 2 for a, b in chosen):
            chosen.append((i, j))
        if len(chosen) >= n_refine:
            break
    best, best_cost = None, np.inf
    for i, j in chosen:
        th = _local(proj, np.array([grid[i], grid[j]]), lo, hi)
        cst = proj.cost(th)
        if cst < best_cost:
            best, best_cost = th, cst
    _, _, c, _, _ = proj.solve(best)
    tau = np.exp(best)
    flags: list[str] = []
    if np.all(c > 0) and abs(best[0] - best[1]) > 1e-9:
        mx = {"k": c.tolist(), "mu": (c * tau).tolist(), "k_e": 0.0}
        params = maxwell_to_burgers(mx)
    else:
        i = int(np.argmax(c))
        params = {"k_m": float(c[i]), "mu_m": float(c[i] * tau[i]), "k_k": float(c[i]),
                  "mu_k": math.inf}
        flags.append("the best Burgers fit is a single Maxwell element: Kelvin element rigid "
                     "(mu_k = inf, k_k nominal)")
    params = check_params(BurgersLaw.name, params)
    r = residuals(BurgersLaw.name, params, w, gp, gpp)
    keys = ("k_m", "mu_m", "k_k", "mu_k")
    if math.isinf(params["mu_k"]):
        se = np.full(4, np.nan)
    else:
        se = _cov_se(_burgers_jacobian(params, w, gp, gpp), r)
    std = {k: float(params[k] * s) for k, s in zip(keys, se)}
    rel = {k: float(s) for k, s in zip(keys, se)}
    for k in keys:
        if np.isfinite(rel[k]) and rel[k] > 0.5:
            flags.append(f"{k}: relative standard error {rel[k]:.2g}: poorly determined by the data")
    t_min, t_max = 1.0 / w.max(), 1.0 / w.min()
    for i, t in enumerate(np.sort(tau)[::-1]):
        if t < t_min or t > t_max:
            flags.append(f"equivalent Maxwell time tau_{i + 1} = {t:.3g} s lies outside the data's "
                         f"1/omega range [{t_min:.3g}, {t_max:.3g}] s")
    if w.size * 2 <= 4:
        flags.append("no residual degrees of freedom: standard errors undefined")
    rs, rl, ro = rmsd_pct(r)
    return FitResult(BurgersLaw.name, params, rs, rl, ro, float(r @ r), std, rel, flags, w, gp, gpp,
                     n_starts=len(chosen), elapsed_s=time.perf_counter() - t0)
