"""Fit Burgers and generalized Maxwell laws to oscillatory data; ``tibpm calibrate`` (no Taichi).

The cost is the seed's, Σ_i [(G'_model/G'_i − 1)² + (G''_model/G''_i − 1)²], over the m data
points; RMSDs are reported in % as sqrt(mean((G'_model/G' − 1)²)) · 100 (and the same for G'',
and over both together).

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

import argparse
import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.optimize import least_squares, nnls

from tibpm.analysis.viscoelastic import (
    check_params,
    complex_modulus,
    dynamic_viscosity,
    maxwell_to_burgers,
    n_parameters,
    zero_shear_viscosity,
)

__all__ = [
    "CalibrationError",
    "FitResult",
    "fit_maxwell",
    "fit_burgers",
    "fit_ranges",
    "split_ranges",
    "parse_ranges",
    "select_range",
    "scale_params",
    "residuals",
    "rmsd_pct",
    "main",
]

MAX_ARMS = 8


class CalibrationError(ValueError):
    """Data that cannot be fitted (too few points, bad values, bad option values)."""


# --------------------------------------------------------------------------- result


@dataclass
class FitResult:
    """The outcome of one fit (SI units).

    Attributes
    ----------
    law, params : the fitted law and its parameters (Pa, Pa·s), valid for ``check_params``.
    rmsd_storage_pct, rmsd_loss_pct, rmsd_pct : RMSD of G'/G'_data − 1, of G'', and of both, in %.
    cost : the seed's cost Σ[(G'_m/G' − 1)² + (G''_m/G'' − 1)²].
    standard_errors : same keys/shapes as ``params``: 1-σ standard errors (NaN where undefined).
    relative_errors : standard_errors / params.
    flags : human-readable remarks on how well the data determine the parameters.
    arm_flags : maxwell only: per arm, codes among "tau_below_data", "tau_above_data",
        "poorly_determined".
    omega, storage, loss : the data fitted, shape (m,).
    auto : for ``arms="auto"``: [{"arms": N, "rmsd_pct": ...}, ...] for each N tried.
    """

    law: str
    params: dict[str, Any]
    rmsd_storage_pct: float
    rmsd_loss_pct: float
    rmsd_pct: float
    cost: float
    standard_errors: dict[str, Any]
    relative_errors: dict[str, Any]
    flags: list[str]
    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    arm_flags: list[list[str]] = field(default_factory=list)
    auto: list[dict[str, Any]] | None = None
    n_starts: int = 0
    elapsed_s: float = 0.0

    def __getitem__(self, key: str) -> Any:  # result["params"] works as well as result.params
        return getattr(self, key)

    @property
    def n_points(self) -> int:
        return int(self.omega.size)

    @property
    def n_params(self) -> int:
        return n_parameters(self.law, self.params)

    @property
    def omega_range(self) -> tuple[float, float]:
        return float(self.omega.min()), float(self.omega.max())

    @property
    def arms(self) -> int | None:
        return len(self.params["k"]) if self.law == "maxwell" else None

    @property
    def zero_shear_viscosity(self) -> float:
        """η₀ of the fitted law [Pa·s] (maxwell Σ μ_i, burgers μ_m)."""
        return zero_shear_viscosity(self.law, self.params)

    def dynamic_viscosity(self, omega: Any = None) -> np.ndarray:
        """μ'(ω) = G''/ω of the fitted law [Pa·s], at ``omega`` (default: the data's ω)."""
        return dynamic_viscosity(self.law, self.params, self.omega if omega is None else omega)

    def moduli(self, omega: Any = None) -> tuple[np.ndarray, np.ndarray]:
        g = complex_modulus(self.law, self.params, self.omega if omega is None else omega)
        return g.real, g.imag

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready summary (non-finite numbers become null)."""
        d = {
            "law": self.law,
            "params": self.params,
            "standard_errors": self.standard_errors,
            "relative_errors": self.relative_errors,
            "rmsd_storage_pct": self.rmsd_storage_pct,
            "rmsd_loss_pct": self.rmsd_loss_pct,
            "rmsd_pct": self.rmsd_pct,
            "cost": self.cost,
            "n_points": self.n_points,
            "n_params": self.n_params,
            "omega_range": list(self.omega_range),
            "dynamic_viscosity": {"omega": self.omega.tolist(),
                                  "value": self.dynamic_viscosity().tolist(),
                                  "units": "Pa s"},
            "zero_shear_viscosity": self.zero_shear_viscosity,
            "flags": self.flags,
        }
        if self.law == "maxwell":
            d["arms"] = self.arms
            d["tau"] = [mu / k for k, mu in zip(self.params["k"], self.params["mu"])]
            d["arm_flags"] = self.arm_flags
        if self.auto is not None:
            d["auto"] = self.auto
        return _json_safe(d)


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# --------------------------------------------------------------------------- basics


def _check_data(omega: Any, gp: Any, gpp: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w = np.asarray(omega, dtype=float).ravel()
    a = np.asarray(gp, dtype=float).ravel()
    b = np.asarray(gpp, dtype=float).ravel()
    if not (w.size == a.size == b.size):
        raise CalibrationError(f"omega, G', G'' have different lengths: {w.size}, {a.size}, {b.size}")
    for name, v in (("omega", w), ("G'", a), ("G''", b)):
        bad = ~(np.isfinite(v) & (v > 0))
        if np.any(bad):
            i = int(np.argmax(bad))
            raise CalibrationError(f"{name}[{i}] = {v[i]!r}: data must be finite and > 0")
    order = np.argsort(w, kind="stable")
    return w[order], a[order], b[order]


def _need_points(m: int, p: int, what: str) -> None:
    if m < p:
        raise CalibrationError(f"{m} data point(s) are fewer than the {p} parameters of {what}")


def residuals(law: str, params: dict, omega: Any, gp: Any, gpp: Any) -> np.ndarray:
    """Relative residuals [(G'_model/G' − 1) (m,), (G''_model/G'' − 1) (m,)] -> shape (2m,)."""
    g = complex_modulus(law, params, omega)
    return np.concatenate([g.real / np.asarray(gp) - 1.0, g.imag / np.asarray(gpp) - 1.0])


def rmsd_pct(r: np.ndarray) -> tuple[float, float, float]:
    """(RMSD of G', of G'', overall) in % from a (2m,) residual vector."""
    m = r.size // 2
    return (float(np.sqrt(np.mean(r[:m] ** 2)) * 100), float(np.sqrt(np.mean(r[m:] ** 2)) * 100),
            float(np.sqrt(np.mean(r ** 2)) * 100))


def _cov_se(jac: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Standard errors of the parameters behind jac (2m, p): sqrt(diag(σ² (JᵀJ)⁻¹))."""
    n, p = jac.shape
    dof = n - p
    if dof <= 0:
        return np.full(p, np.nan)
    s2 = float(r @ r) / dof
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    if s.size == 0 or s[0] == 0:
        return np.full(p, np.inf)
    s_floor = np.maximum(s, s[0] * 1e-15)
    cov = (vt.T / s_floor ** 2) @ vt
    return np.sqrt(np.maximum(np.diag(cov), 0.0) * s2)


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
    params = check_params("maxwell", {"k": kk.tolist(), "mu": (kk * tt).tolist(), "k_e": k_e})
    w, gp, gpp = proj.w, proj.gp, proj.gpp
    r = residuals("maxwell", params, w, gp, gpp)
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
            raise CalibrationError(f"arms must be a positive integer or 'auto', got {arms!r}")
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
            raise CalibrationError(f"arms must be a positive integer or 'auto', got {arms!r}")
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
    r = residuals("maxwell", params, w, gp, gpp)
    rs, rl, ro = rmsd_pct(r)
    return FitResult("maxwell", params, rs, rl, ro, float(r @ r), std, rel, flags, w, gp, gpp,
                     arm_flags=arm_flags, auto=auto, n_starts=total_starts,
                     elapsed_s=time.perf_counter() - t0)


# --------------------------------------------------------------------------- burgers


def _burgers_jacobian(p: dict, w, gp, gpp) -> np.ndarray:
    """d residual / d (log k_m, log mu_m, log k_k, log mu_k): shape (2m, 4)."""
    g = complex_modulus("burgers", p, w)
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
    params = check_params("burgers", params)
    r = residuals("burgers", params, w, gp, gpp)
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
    return FitResult("burgers", params, rs, rl, ro, float(r @ r), std, rel, flags, w, gp, gpp,
                     n_starts=len(chosen), elapsed_s=time.perf_counter() - t0)


# --------------------------------------------------------------------------- ranges & scaling


def split_ranges(omega: Any, k: int) -> list[tuple[float, float]]:
    """Split the sorted data into ``k`` runs of consecutive points of nearly equal counts.

    Returns [(ω_first, ω_last), ...] [rad/s] of each run, like the seed's sub-range table.
    """
    w = np.sort(np.asarray(omega, dtype=float).ravel())
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise CalibrationError(f"split must be a positive integer, got {k!r}")
    if k > w.size:
        raise CalibrationError(f"cannot split {w.size} points into {k} ranges")
    return [(float(p[0]), float(p[-1])) for p in np.array_split(w, k)]


def parse_ranges(text: str) -> list[tuple[float, float]]:
    """Parse "0.6-1.9,2.7-8.1" (also "1e-1:2e0") into [(0.6, 1.9), (2.7, 8.1)] [rad/s]."""
    import re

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
    """Fit ``law`` ("burgers" or "maxwell") separately on each (lo, hi) range [rad/s]."""
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    out = []
    for lo, hi in ranges:
        sel = select_range(w, lo, hi)
        if not np.any(sel):
            raise CalibrationError(f"no data point in the range {lo:g}-{hi:g} rad/s")
        try:
            out.append(_fit(law, w[sel], gp[sel], gpp[sel], **kwargs))
        except CalibrationError as exc:
            raise CalibrationError(f"range {lo:g}-{hi:g} rad/s: {exc}") from None
    return out


def _fit(law: str, w, gp, gpp, **kwargs) -> FitResult:
    if law == "burgers":
        kwargs = {k: v for k, v in kwargs.items() if k in ("n_grid", "n_refine", "seed")}
        return fit_burgers(w, gp, gpp, **kwargs)
    if law == "maxwell":
        return fit_maxwell(w, gp, gpp, **kwargs)
    raise CalibrationError(f"unknown law {law!r} for fitting; use burgers or maxwell")


def scale_params(law: str, params: dict, beta: float) -> dict:
    """Macro -> micro: every stiffness and viscosity divided by β (G*_sample = β G*_law)."""
    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and beta > 0):
        raise CalibrationError(f"beta must be a finite number > 0, got {beta!r}")
    p = check_params(law, params)
    out = {}
    for key, v in p.items():
        out[key] = [x / beta for x in v] if isinstance(v, list) else v / beta
    return check_params(law, out)


# --------------------------------------------------------------------------- CLI


class _UsageError(Exception):
    pass


class _HelpExit(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # no SystemExit from inside main()
        raise _UsageError(message)

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise _HelpExit(status)


def _arms_arg(s: str):
    if s == "auto":
        return s
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'auto', got {s!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'auto', got {s!r}")
    return n


def _positive_float(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {s!r}")
    return v


def _positive_int(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {s!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {s!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tibpm calibrate",
                description="Fit a Burgers or generalized Maxwell law to oscillatory rheometer "
                            "data (G', G'' against omega) and write the bond-law parameters.")
    p.add_argument("data", metavar="DATA",
                   help="CSV/whitespace table, RepTate .tts/.osc, or a tibpm rheometer record .nc")
    p.add_argument("--law", required=True, choices=("burgers", "maxwell"))
    p.add_argument("--arms", type=_arms_arg, default=None,
                   help="maxwell: number of arms, or 'auto' (default auto)")
    p.add_argument("--max-arms", type=_positive_int, default=MAX_ARMS,
                   help=f"largest arm count tried by --arms auto (default {MAX_ARMS})")
    p.add_argument("--auto-rtol", type=float, default=0.1,
                   help="--arms auto: N is enough when RMSD(N) - RMSD(N+1) <= "
                        "max(auto-atol, auto-rtol * RMSD(N+1)) (default 0.1)")
    p.add_argument("--auto-atol", type=float, default=0.02,
                   help="--arms auto: absolute tolerance in RMSD percentage points (default 0.02)")
    p.add_argument("--no-k-e", action="store_true", help="maxwell: no parallel spring (k_e = 0)")
    p.add_argument("--omega-min", type=_positive_float, metavar="W",
                   help="use only data with omega >= W [rad/s]")
    p.add_argument("--omega-max", type=_positive_float, metavar="W",
                   help="use only data with omega <= W [rad/s]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--split", type=_positive_int, metavar="K",
                   help="also fit K sub-ranges of consecutive points (nearly equal counts)")
    g.add_argument("--ranges", metavar="LIST",
                   help="also fit these sub-ranges [rad/s], e.g. '0.6-1.9,2.7-8.1'")
    b = p.add_mutually_exclusive_group()
    b.add_argument("--beta", type=_positive_float, metavar="B",
                   help="micro-macro factor: the written bond law is the fitted law / B")
    b.add_argument("--beta-from", metavar="RECORD.nc",
                   help="read beta as micro_macro_factor from a tibpm rheometer record")
    p.add_argument("--out", metavar="PARAMS.toml",
                   help="write the bond-law parameter file (with sub-ranges also "
                        "STEM_range<i>.toml per range)")
    p.add_argument("--plot", metavar="PNG", help="plot data and fit (log-log)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.add_argument("--drop-bad", action="store_true",
                   help="drop bad data rows with a warning instead of failing")
    p.add_argument("--omega-unit", choices=("rad/s", "Hz"),
                   help="unit of the frequency column (overrides the header)")
    p.add_argument("--modulus-unit", choices=("Pa", "kPa", "MPa", "GPa"),
                   help="unit of the moduli columns (overrides the header)")
    p.add_argument("--starts", type=int, default=8,
                   help="maxwell: random starts besides the deterministic ones (default 8)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    return p


def _fmt(x: float) -> str:
    if x is None or not np.isfinite(x):
        return str(x)
    return f"{x:.5g}"


def _describe(res: FitResult, title: str) -> list[str]:
    lines = [title]
    if res.law == "maxwell":
        lines.append(f"  {'arm':>3}  {'k [Pa]':>12} {'± se':>10}  {'mu [Pa s]':>12} {'± se':>10}"
                     f"  {'tau [s]':>10}  flags")
        p, s = res.params, res.standard_errors
        for i, (k, mu) in enumerate(zip(p["k"], p["mu"])):
            lines.append(f"  {i + 1:>3}  {_fmt(k):>12} {_fmt(s['k'][i]):>10}  {_fmt(mu):>12} "
                         f"{_fmt(s['mu'][i]):>10}  {_fmt(mu / k):>10}  "
                         f"{','.join(res.arm_flags[i]) if res.arm_flags else ''}")
        lines.append(f"  k_e = {_fmt(p['k_e'])} Pa ± {_fmt(s['k_e'])}")
    else:
        for key in ("k_m", "mu_m", "k_k", "mu_k"):
            unit = "Pa s" if key.startswith("mu") else "Pa"
            lines.append(f"  {key:5s} = {_fmt(res.params[key]):>12} {unit:5s} ± "
                         f"{_fmt(res.standard_errors[key])}")
    lines.append(f"  RMSD G' {res.rmsd_storage_pct:.3g} %, G'' {res.rmsd_loss_pct:.3g} %, "
                 f"overall {res.rmsd_pct:.3g} %  ({res.n_points} points, "
                 f"omega {res.omega_range[0]:.4g}-{res.omega_range[1]:.4g} rad/s)")
    w10 = 10.0
    lines.append(f"  eta0 = {_fmt(res.zero_shear_viscosity)} Pa s;  mu'(10 rad/s) = "
                 f"{_fmt(float(res.dynamic_viscosity(w10)))} Pa s")
    for f in res.flags:
        lines.append(f"  note: {f}")
    return lines


_RG1, _RG2 = "RMSD G'", "RMSD G''"


def _range_table(results: list[tuple[str, FitResult]]) -> list[str]:
    law = results[0][1].law
    if law == "burgers":
        head = f"  {'omega range [rad/s]':>22} {'mu_m [Pa s]':>12} {'mu_k [Pa s]':>12} " \
               f"{'k_m [Pa]':>12} {'k_k [Pa]':>12} {_RG1:>8} {_RG2:>8}"
        rows = [head]
        for label, r in results:
            p = r.params
            rows.append(f"  {label:>22} {_fmt(p['mu_m']):>12} {_fmt(p['mu_k']):>12} "
                        f"{_fmt(p['k_m']):>12} {_fmt(p['k_k']):>12} {r.rmsd_storage_pct:7.3g}% "
                        f"{r.rmsd_loss_pct:7.3g}%")
        return rows
    rows = [f"  {'omega range [rad/s]':>22} {'arms':>4} {'eta0 [Pa s]':>12} {_RG1:>8} "
            f"{_RG2:>8}"]
    for label, r in results:
        rows.append(f"  {label:>22} {r.arms:>4} {_fmt(r.zero_shear_viscosity):>12} "
                    f"{r.rmsd_storage_pct:7.3g}% {r.rmsd_loss_pct:7.3g}%")
    return rows


def _plot(path: str, full: FitResult, subs: list[tuple[str, FitResult]], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    w = full.omega
    ax.loglog(w, full.storage, "o", mfc="none", color="C0", label="G' data")
    ax.loglog(w, full.loss, "s", mfc="none", color="C1", label="G'' data")
    wd = np.geomspace(w.min(), w.max(), 300)
    gp, gpp = full.moduli(wd)
    lab = "full range" if subs else f"{full.law} fit"
    ax.loglog(wd, gp, "-", color="C0", label=f"G' {lab}")
    ax.loglog(wd, gpp, "-", color="C1", label=f"G'' {lab}")
    r = residuals(full.law, full.params, w, full.storage, full.loss) * 100
    ax2.semilogx(w, r[: w.size], "o-", color="C0", ms=3, label="G'")
    ax2.semilogx(w, r[w.size:], "s-", color="C1", ms=3, label="G''")
    for i, (label, s) in enumerate(subs):
        ws = np.geomspace(s.omega.min(), s.omega.max(), 60)
        a, b = s.moduli(ws)
        ax.loglog(ws, a, "--", color="k", lw=1.2, label="sub-range fits" if i == 0 else None)
        ax.loglog(ws, b, "--", color="k", lw=1.2)
        rs = residuals(s.law, s.params, s.omega, s.storage, s.loss) * 100
        ax2.semilogx(s.omega, rs[: s.omega.size], "k.", ms=3)
        ax2.semilogx(s.omega, rs[s.omega.size:], "k.", ms=3)
    ax.set_ylabel("modulus [Pa]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax2.axhline(0, color="0.5", lw=0.8)
    ax2.set_xlabel("omega [rad/s]")
    ax2.set_ylabel("model/data - 1 [%]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _range_path(out: str, i: int) -> str:
    stem, ext = os.path.splitext(out)
    return f"{stem}_range{i}{ext or '.toml'}"


def _write(path: str, res: FitResult, beta: float, source: str, argv: Sequence[str],
           label: str | None = None) -> None:
    from tibpm.paramfile import write_params

    bond = scale_params(res.law, res.params, beta)
    meta = {
        "source": os.path.abspath(source),
        "beta": beta,
        "beta_note": ("bond-law parameters = fitted material law / beta" if beta != 1.0 else
                      "beta = 1: no micro-macro factor given, parameters are the fitted material law"),
        "omega_min": res.omega_range[0],
        "omega_max": res.omega_range[1],
        "n_points": res.n_points,
        "rmsd_storage_pct": res.rmsd_storage_pct,
        "rmsd_loss_pct": res.rmsd_loss_pct,
        "rmsd_pct": res.rmsd_pct,
        "zero_shear_viscosity_material": res.zero_shear_viscosity,
        "material_params": res.params,
    }
    if label:
        meta["range"] = label
    cmd = "tibpm calibrate " + " ".join(argv)
    write_params(path, res.law, bond, meta, comment=f"written by {cmd}")


def _run(args, argv: Sequence[str]) -> int:
    from tibpm.analysis.rheodata import read_micro_macro_factor, read_rheo

    if args.law == "burgers" and (args.arms is not None or args.no_k_e):
        raise CalibrationError("--arms and --no-k-e apply to --law maxwell only")
    data = read_rheo(args.data, omega_unit=args.omega_unit, modulus_unit=args.modulus_unit,
                     drop_bad=args.drop_bad)
    from tibpm.analysis.data_doubts import data_doubts, fit_doubt

    for text in data_doubts(data):
        warnings.warn(text, UserWarning, stacklevel=2)
    w, gp, gpp = data.omega, data.storage, data.loss
    sel = np.ones(w.size, bool)
    if args.omega_min is not None:
        sel &= w >= args.omega_min
    if args.omega_max is not None:
        sel &= w <= args.omega_max
    if not np.any(sel):
        raise CalibrationError(f"{args.data}: no data point within the omega limits")
    w, gp, gpp = w[sel], gp[sel], gpp[sel]
    beta = 1.0
    if args.beta is not None:
        beta = args.beta
    elif args.beta_from is not None:
        beta = read_micro_macro_factor(args.beta_from)
    kwargs: dict[str, Any] = {}
    if args.law == "maxwell":
        kwargs = {"arms": "auto" if args.arms is None else args.arms, "fit_k_e": not args.no_k_e,
                  "max_arms": args.max_arms, "auto_rtol": args.auto_rtol,
                  "auto_atol_pct": args.auto_atol, "n_starts": max(args.starts, 0),
                  "seed": args.seed}
    try:
        full = _fit(args.law, w, gp, gpp, **kwargs)
    except CalibrationError as exc:
        raise CalibrationError(f"{args.data}: {exc}") from None
    doubt = fit_doubt(full, "full-range fit")
    if doubt:
        warnings.warn(doubt, UserWarning, stacklevel=2)
    ranges = None
    if args.split is not None:
        ranges = split_ranges(w, args.split)
    elif args.ranges is not None:
        ranges = parse_ranges(args.ranges)
    subs: list[tuple[str, FitResult]] = []
    if ranges:
        try:
            res = fit_ranges(w, gp, gpp, args.law, ranges, **kwargs)
        except CalibrationError as exc:
            raise CalibrationError(f"{args.data}: {exc}") from None
        subs = [(f"{r.omega_range[0]:.4g}-{r.omega_range[1]:.4g}", r) for r in res]
    written = []
    if args.out:
        _write(args.out, full, beta, args.data, argv)
        written.append(args.out)
        for i, (label, r) in enumerate(subs, 1):
            pth = _range_path(args.out, i)
            _write(pth, r, beta, args.data, argv, label=label)
            written.append(pth)
    if args.plot:
        _plot(args.plot, full, subs, f"{os.path.basename(args.data)}: {args.law}, "
                                     f"RMSD {full.rmsd_pct:.3g} %")
    if args.json:
        d = full.to_dict()
        d["source"] = args.data
        d["beta"] = beta
        d["bond_params"] = scale_params(full.law, full.params, beta)
        if subs:
            d["ranges"] = []
            for label, r in subs:
                rd = r.to_dict()
                rd["bond_params"] = scale_params(r.law, r.params, beta)
                d["ranges"].append(rd)
        d["written"] = written
        print(json.dumps(_json_safe(d), indent=1))
        return 0
    lines = _describe(full, f"tibpm calibrate: {args.data}: {full.law}"
                            + (f", {full.arms} arm(s)" if full.law == "maxwell" else ""))
    if subs:
        lines.append("")
        lines.append("sub-range fits:")
        lines.extend(_range_table([(f"all {full.omega_range[0]:.4g}-{full.omega_range[1]:.4g}",
                                    full)] + subs))
    if data.micro_macro_factor is not None and args.beta is None and args.beta_from is None:
        lines.append(f"note: {args.data} holds micro_macro_factor = {data.micro_macro_factor:g}; "
                     f"pass --beta-from {args.data} to write bond-law parameters")
    if beta != 1.0:
        lines.append(f"bond law = fitted law / beta, beta = {beta:g}")
    for pth in written:
        lines.append(f"wrote {pth}")
    if args.plot:
        lines.append(f"wrote {args.plot}")
    print("\n".join(lines))
    return 0


def parse_args(parser: _Parser, argv: Sequence[str]):
    """(args, None), or (None, exit status) after a usage error (2) or --help (0)."""
    try:
        return parser.parse_args(argv), None
    except _UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return None, 2
    except _HelpExit as exc:
        return None, int(exc.args[0] or 0) if exc.args else 0


def main(argv: list[str] | None = None) -> int:
    """``tibpm calibrate`` entry point; returns the exit status (0 ok, 2 bad data or options,
    1 a file that could not be written, 130 interrupted)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args, status = parse_args(build_parser(), argv)
    if args is None:
        return status
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rc = _run(args, argv)
        except (ValueError, OSError, KeyboardInterrupt) as exc:
            # bad data or options (CalibrationError, RheoDataError, ParamFileError): 2; a file
            # that could not be written: 1; Ctrl-C: 130 (README: "Exit codes")
            rc = 130 if isinstance(exc, KeyboardInterrupt) else 2 if isinstance(
                exc, ValueError) else 1
            msg = "interrupted (Ctrl-C)" if rc == 130 else str(exc)
            for wmsg in caught:
                print(f"tibpm calibrate: warning: {wmsg.message}", file=sys.stderr)
            caught.clear()
            print(f"tibpm calibrate: error: {msg}", file=sys.stderr)
        for wmsg in caught:
            print(f"tibpm calibrate: warning: {wmsg.message}", file=sys.stderr)
    return rc


if __name__ == "__main__":  # python -m tibpm.analysis.calibrate
    sys.exit(main())
