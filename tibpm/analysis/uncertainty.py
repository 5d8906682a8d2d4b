"""Uncertainty of a fitted law (no Taichi): confidence intervals of its parameters and of
the predictions derived from them (μ′(ω), η₀, G′(ω), G″(ω), a process prediction), two ways.

Both work on the fit's residual vector r(params) (n,), e.g. the relative residuals
[G′_model/G′ − 1, G″_model/G″ − 1] (2m,) of a sweep (:func:`tibpm.analysis.fit_common.residuals`)
or G_model(t)/G(t) − 1 of a relaxation (:func:`tibpm.analysis.time_domain.time_residuals`), and
x = log of the nonzero parameters (p,); parameters that come out exactly 0 (an NNLS k_e) are
held, not varied.

* Linearised covariance (:func:`covariance_from_residuals`): J = ∂r/∂x (central differences
  at the optimum), σ² = rᵀr/(n − p) estimates the data's relative noise, cov(x) = σ² (JᵀJ)⁺. A
  derived q has var(log q) = gᵀ cov g, g = ∂ log q/∂x, and the interval q · exp(± t · sd), t
  Student's quantile at n − p degrees of freedom (``log=False``: q ± t · sd, for a q that
  crosses 0 such as a stress history).
* Bootstrap over data points (:func:`bootstrap_fits`, :func:`frequency_bootstrap`): B refits,
  each by least squares from the fit (a local refit: the resample's optimum near the original
  one), to resampled data; the interval of q is q · exp of the percentiles of log(q_b/q)
  (level/2 each side). Kind "residuals" (the default): the fit's residuals, centred and
  × sqrt(n/(n − p)) (a fit's residuals are smaller than the noise by that factor on average),
  drawn with replacement onto the fitted curve at the data's own ω or t. Kind "pairs": the
  data rows (one ω with its G′ and G″, or one time) drawn with replacement, the percentiles
  widened by sqrt(n/(n − p)); a pairs resample of 16 points misses the lowest ω in
  (15/16)¹⁶ = 36 % of the draws, and η₀ is then an extrapolation (results/calibration.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import t as student_t

from tibpm.analysis.fit_common import residuals
from tibpm.analysis.viscoelastic import dynamic_viscosity, moduli, zero_shear_viscosity
from tibpm.laws.registry import law_class

__all__ = ["ParameterCovariance", "BootstrapIntervals", "covariance_from_residuals",
           "parameter_covariance", "bootstrap_fits", "frequency_bootstrap", "prediction_bands",
           "interval_meta", "covariance_from_meta"]

#: central-difference step in log parameter
LOG_STEP = 1e-6
#: bootstrap resamples of ``--bootstrap`` when no number is given
BOOTSTRAP_DEFAULT = 200
#: the resampling kinds of :func:`bootstrap_fits` and :func:`frequency_bootstrap`
BOOTSTRAP_KINDS = ("residuals", "pairs")


def _log_gradient(law: str, params: dict, quantity: Callable[[dict], Any], log: bool):
    """(q0, g): q0 = quantity(params) and g (p, q0.size) its derivative (of log q when ``log``)
    in the log of each free parameter (central differences)."""
    x0 = _log_vector(law, params)
    q0 = np.asarray(quantity(params), float)
    f = (lambda q: np.log(q)) if log else (lambda q: q)
    grad = np.empty((x0.size,) + q0.shape)
    for i in range(x0.size):
        hi, lo = x0.copy(), x0.copy()
        hi[i] += LOG_STEP
        lo[i] -= LOG_STEP
        grad[i] = (f(np.asarray(quantity(_params_of(law, params, hi)), float))
                   - f(np.asarray(quantity(_params_of(law, params, lo)), float))) / (2 * LOG_STEP)
    return q0, grad.reshape(x0.size, -1)


@dataclass
class ParameterCovariance:
    """The linearised covariance of a fit.

    law, params: the fitted law and parameters (SI); names: "k[0]", ..., one per free
    parameter; log_cov: (p, p) covariance of their natural logs; sigma: the relative noise
    estimate sqrt(rᵀr/dof); dof: n − p; level: the confidence level of the intervals.
    """

    law: str
    params: dict
    names: list
    log_cov: np.ndarray
    sigma: float
    dof: int
    level: float = 0.95

    @property
    def t_factor(self) -> float:
        """Student's quantile of ``level`` (two-sided) at ``dof`` degrees of freedom."""
        return float(student_t.ppf(0.5 + self.level / 2, max(self.dof, 1)))

    @property
    def method(self) -> str:
        return ("linearised covariance from the Jacobian at the optimum, "
                f"Student t at {self.dof} degrees of freedom")

    def interval(self, quantity: Callable[[dict], Any], log: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, low, high) of ``quantity(params)`` (scalar or array; > 0 when ``log``) at
        ``level``; ``log=False``: value ± t · sd (a quantity that may be 0 or change sign)."""
        q0, g = _log_gradient(self.law, self.params, quantity, log)
        sd = np.sqrt(np.maximum(np.einsum("ik,ij,jk->k", g, self.log_cov, g), 0.0))
        sd = sd.reshape(q0.shape)
        if not log:
            return q0, q0 - self.t_factor * sd, q0 + self.t_factor * sd
        f = np.exp(self.t_factor * sd)
        return q0, q0 / f, q0 * f

    def parameter_intervals(self) -> dict[str, tuple[float, float, float]]:
        """{name: (value, low, high)} of every free parameter at ``level``."""
        x0 = _log_vector(self.law, self.params)
        sd = np.sqrt(np.maximum(np.diag(self.log_cov), 0.0))
        f = np.exp(self.t_factor * sd)
        return {n: (float(np.exp(v)), float(np.exp(v) / fi), float(np.exp(v) * fi))
                for n, v, fi in zip(self.names, x0, f)}

    def moved_to(self, law: str, params: Mapping[str, Any]) -> "ParameterCovariance":
        """The same covariance about other parameters of the same free set, e.g. the bond law
        = material law / β or a law shifted in temperature (each a constant factor on every
        parameter, so the covariance of the logs is unchanged). ValueError when the free
        parameters differ."""
        params = dict(params)
        names = [n if i is None else f"{n}[{i}]" for n, i in _free(law, params)]
        if names != list(self.names):
            raise ValueError(f"the covariance is of parameters {self.names}, the law has "
                             f"{names}")
        return ParameterCovariance(law, params, names, self.log_cov, self.sigma, self.dof,
                                   self.level)


def _free(law: str, params: Mapping[str, Any]) -> list[tuple[str, int | None]]:
    """(name, index or None) of every parameter > 0, in the law's schema order."""
    out = []
    for p in law_class(law).parameters:
        v = params.get(p.name)
        if v is None:
            continue
        if p.vector:
            out += [(p.name, i) for i, vi in enumerate(v) if vi > 0]
        elif v > 0:
            out.append((p.name, None))
    return out


def _log_vector(law: str, params: Mapping[str, Any]) -> np.ndarray:
    return np.log([params[n] if i is None else params[n][i] for n, i in _free(law, params)])


def _params_of(law: str, params: Mapping[str, Any], x: np.ndarray) -> dict:
    """``params`` with its free parameters replaced by exp(x)."""
    out = {k: (list(v) if isinstance(v, (list, tuple, np.ndarray)) else v)
           for k, v in params.items()}
    for (n, i), xi in zip(_free(law, params), x):
        if i is None:
            out[n] = float(np.exp(xi))
        else:
            out[n][i] = float(np.exp(xi))
    return out


def covariance_from_residuals(law: str, params: Mapping[str, Any],
                              resid: Callable[[dict], np.ndarray],
                              level: float = 0.95) -> ParameterCovariance:
    """The linearised covariance of ``params`` fitted by least squares on ``resid(params)``
    (n,) (residuals of equal variance: relative ones for data spread over decades)."""
    params = dict(params)
    names = [n if i is None else f"{n}[{i}]" for n, i in _free(law, params)]
    x0 = _log_vector(law, params)
    r0 = np.asarray(resid(params), float)
    jac = np.empty((r0.size, x0.size))
    for i in range(x0.size):
        hi, lo = x0.copy(), x0.copy()
        hi[i] += LOG_STEP
        lo[i] -= LOG_STEP
        jac[:, i] = (np.asarray(resid(_params_of(law, params, hi)))
                     - np.asarray(resid(_params_of(law, params, lo)))) / (2 * LOG_STEP)
    dof = r0.size - x0.size
    if dof <= 0:
        cov = np.full((x0.size, x0.size), np.inf)
        return ParameterCovariance(law, params, names, cov, float("nan"), dof, level)
    s2 = float(r0 @ r0) / dof
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > s[0] * 1e-12 if s.size else s.astype(bool)
    cov = (vt[keep].T / s[keep] ** 2) @ vt[keep] * s2
    return ParameterCovariance(law, params, names, cov, float(np.sqrt(s2)), dof, level)


def parameter_covariance(law: str, params: Mapping[str, Any], omega: Any, gp: Any, gpp: Any,
                         level: float = 0.95) -> ParameterCovariance:
    """The linearised covariance of ``params`` fitted to G′, G″ [Pa] at ω [rad/s] (m,)."""
    return covariance_from_residuals(law, params,
                                     lambda p: residuals(law, p, omega, gp, gpp), level)


@dataclass
class BootstrapIntervals:
    """Refits of a law to resamples of its data rows (:func:`bootstrap_fits`).

    law, params: the fit to all the data; log_x: (B, p) log of the free parameters of each
    refit that converged; names: the free parameters; n, p: residuals and free parameters of
    the fit; requested: B asked for; seed; level; kind: "pairs" (data rows resampled, the
    percentiles widened by sqrt(n/(n − p))) or "residuals" (the fit's residuals, scaled by
    sqrt(n/(n − p)), resampled onto the fitted curve at the data's own ω).
    """

    law: str
    params: dict
    names: list
    log_x: np.ndarray
    n: int
    p: int
    requested: int
    seed: int
    level: float = 0.95
    failed: int = 0
    kind: str = "pairs"

    @property
    def widen(self) -> float:
        """sqrt(n/(n − p)) for "pairs" (the degrees of freedom the fit spends, put back; the
        "residuals" kind scales the residuals instead), else 1."""
        return float(np.sqrt(self.n / max(self.n - self.p, 1))) if self.kind == "pairs" else 1.0

    @property
    def method(self) -> str:
        what = ("data points resampled, percentiles of log q widened by sqrt(n/(n-p)) = "
                f"{self.widen:.4g}" if self.kind == "pairs" else
                "residuals x sqrt(n/(n-p)) resampled onto the fitted curve, percentiles of "
                "log q")
        return (f"bootstrap over data points ({self.kind}): {self.log_x.shape[0]} of "
                f"{self.requested} resamples refitted (seed {self.seed}), {what}")

    def samples(self, quantity: Callable[[dict], Any]) -> np.ndarray:
        """quantity at every refit: (B,) + shape of quantity."""
        return np.array([np.asarray(quantity(_params_of(self.law, self.params, x)), float)
                         for x in self.log_x])

    def interval(self, quantity: Callable[[dict], Any], log: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, low, high) of ``quantity`` (> 0 when ``log``) at ``level``."""
        q0 = np.asarray(quantity(self.params), float)
        qs = self.samples(quantity)
        a = 100 * (0.5 - self.level / 2)
        if log:
            d = np.log(qs) - np.log(q0)
            lo, hi = np.percentile(d, [a, 100 - a], axis=0) * self.widen
            return q0, q0 * np.exp(lo), q0 * np.exp(hi)
        lo, hi = np.percentile(qs - q0, [a, 100 - a], axis=0) * self.widen
        return q0, q0 + lo, q0 + hi

    def parameter_intervals(self) -> dict[str, tuple[float, float, float]]:
        """{name: (value, low, high)} of every free parameter at ``level``."""
        x0 = _log_vector(self.law, self.params)
        a = 100 * (0.5 - self.level / 2)
        lo, hi = np.percentile(self.log_x - x0, [a, 100 - a], axis=0) * self.widen
        return {n: (float(np.exp(v)), float(np.exp(v + l)), float(np.exp(v + h)))
                for n, v, l, h in zip(self.names, x0, lo, hi)}


def _residual_pool(r: np.ndarray, p: int) -> np.ndarray:
    """The residuals r (n,) of a fit of p parameters, centred and × sqrt(n/(n − p)): the pool a
    residual bootstrap draws from (a fit's residuals are smaller than the noise by that
    factor on average)."""
    return (r - r.mean()) * np.sqrt(r.size / max(r.size - p, 1))


def _refit(law: str, params: dict, resid: Callable[[dict], np.ndarray]) -> np.ndarray | None:
    """The log free parameters minimising ``resid`` from ``params`` (``least_squares``,
    Levenberg–Marquardt), None when it fails or does not converge."""
    x0 = _log_vector(law, params)

    def fun(x):
        with np.errstate(over="ignore", invalid="ignore"):
            r = np.asarray(resid(_params_of(law, params, x)), float)
        return np.where(np.isfinite(r), r, 1e3)
    try:
        sol = least_squares(fun, x0, method="lm", xtol=1e-10, ftol=1e-12,
                            max_nfev=100 * (x0.size + 1))
    except (ValueError, np.linalg.LinAlgError, FloatingPointError, OverflowError):
        return None
    if sol.status <= 0 or not np.all(np.isfinite(sol.x)):
        return None
    return sol.x


def bootstrap_fits(law: str, params: Mapping[str, Any], resid: Callable[[dict], np.ndarray],
                   rows: Any, n_boot: int = BOOTSTRAP_DEFAULT, seed: int = 0,
                   level: float = 0.95, kind: str = "residuals",
                   relative: bool = True) -> BootstrapIntervals:
    """Refit ``params`` to ``n_boot`` resamples of the data. ``resid(params)`` (n,) are the
    residuals of the fit, ``rows`` (n,) the data row (0 … m − 1) each belongs to. ``kind``
    "pairs": m rows drawn with replacement (counts c_j), the refit minimising Σ c_j r_j²;
    "residuals": synthetic data with the fit's residuals e* (centred, × sqrt(n/(n − p)), drawn
    with replacement) on the fitted curve: model/(1 + e*) for ``relative`` residuals
    (model/data − 1), model + e* otherwise. Each refit is ``least_squares`` in log
    parameters from the fit; one that fails or does not converge is counted in ``failed``."""
    if kind not in BOOTSTRAP_KINDS:
        raise ValueError(f"bootstrap kind {kind!r}: expected one of {', '.join(BOOTSTRAP_KINDS)}")
    params = dict(params)
    rows = np.asarray(rows, int)
    m = int(rows.max()) + 1
    names = [n if i is None else f"{n}[{i}]" for n, i in _free(law, params)]
    x0 = _log_vector(law, params)
    r_fit = np.asarray(resid(params), float)
    e_pool = _residual_pool(r_fit, x0.size)
    rng = np.random.default_rng(seed)
    out, failed = [], 0
    for _ in range(int(n_boot)):
        if kind == "pairs":
            weight = np.sqrt(np.bincount(rng.integers(0, m, m), minlength=m)[rows])
            fun = (lambda p, weight=weight: np.asarray(resid(p), float) * weight)
        else:
            e = e_pool[rng.integers(0, e_pool.size, e_pool.size)]
            fun = ((lambda p, e=e: (1 + np.asarray(resid(p), float)) * (1 + e) / (1 + r_fit) - 1)
                   if relative else
                   (lambda p, e=e: np.asarray(resid(p), float) - r_fit - e))
        x = _refit(law, params, fun)
        if x is None:
            failed += 1
        else:
            out.append(x)
    log_x = np.array(out).reshape(len(out), x0.size)
    return BootstrapIntervals(law, params, names, log_x, rows.size, x0.size, int(n_boot), seed,
                              level, failed, kind)


def frequency_bootstrap(law: str, params: Mapping[str, Any], omega: Any, gp: Any, gpp: Any,
                        n_boot: int = BOOTSTRAP_DEFAULT, seed: int = 0, level: float = 0.95,
                        kind: str = "residuals") -> BootstrapIntervals:
    """Bootstrap refits of a fit to G′, G″ [Pa] at ω [rad/s] (m,). ``kind`` "pairs": the data
    rows (one ω with its G′ and G″) resampled with replacement (:func:`bootstrap_fits`);
    "residuals": synthetic data model/(1 + e*) at the data's ω, e* drawn with replacement
    from the fit's 2m relative residuals (centred, × sqrt(2m/(2m − p))). A generalized
    Maxwell law is refitted by its variable projection (log τ_i from the fit's, k_i and k_e
    by NNLS: :mod:`tibpm.analysis.fit_arms`); an arm or k_e that comes out 0 is kept at
    1e-300."""
    if kind not in BOOTSTRAP_KINDS:
        raise ValueError(f"bootstrap kind {kind!r}: expected one of {', '.join(BOOTSTRAP_KINDS)}")
    w, a, b = (np.asarray(v, float) for v in (omega, gp, gpp))
    m = w.size
    params = dict(params)
    x0 = _log_vector(law, params)
    r_fit = residuals(law, params, w, a, b)
    e_pool = _residual_pool(r_fit, x0.size)
    model_gp, model_gpp = moduli(law, params, w)
    rng = np.random.default_rng(seed)

    def resample():
        """(ω, G′, G″) of one resample."""
        if kind == "pairs":
            idx = rng.integers(0, m, m)
            return w[idx], a[idx], b[idx]
        e = e_pool[rng.integers(0, e_pool.size, 2 * m)]
        return w, model_gp / (1 + e[:m]), model_gpp / (1 + e[m:])

    arms = isinstance(params.get("k"), (list, tuple, np.ndarray)) and len(params["k"]) > 0
    if not (arms and "mu" in params and "k_e" in params):   # not Maxwell arms: refit them all
        out, failed = [], 0
        for _ in range(int(n_boot)):
            ws, gs1, gs2 = resample()
            sol = _refit(law, params, lambda p: residuals(law, p, ws, gs1, gs2))
            if sol is None:
                failed += 1
            else:
                out.append(sol)
        log_x = np.array(out).reshape(len(out), x0.size)
        return BootstrapIntervals(law, params, [n if i is None else f"{n}[{i}]" for n, i in
                                                _free(law, params)], log_x, 2 * m, x0.size,
                                  int(n_boot), seed, level, failed, kind)
    from tibpm.analysis.fit_arms import _bounds, _local, _Projection

    names = [n if i is None else f"{n}[{i}]" for n, i in _free(law, params)]
    k0 = np.asarray(params["k"], float)
    theta0 = np.log(np.asarray(params["mu"], float) / k0)
    lo, hi, _, _ = _bounds(w)
    fit_k_e = params["k_e"] > 0
    out = []
    for _ in range(int(n_boot)):
        proj = _Projection(*resample(), fit_k_e)
        theta = _local(proj, theta0, lo, hi)
        c = proj.solve(theta)[2]
        order = np.argsort(-theta)                    # slowest first, as the fit's arms
        k = np.maximum(c[: theta.size][order], 1e-300)
        p = {"k": k.tolist(), "mu": (k * np.exp(theta[order])).tolist(),
             "k_e": max(float(c[-1]), 1e-300) if fit_k_e else 0.0}
        out.append(_log_vector(law, {**params, **p}))
    log_x = np.array(out).reshape(len(out), x0.size)
    return BootstrapIntervals(law, params, names, log_x, 2 * m, x0.size, int(n_boot), seed,
                              level, 0, kind)


def _band(est, f, log: bool = True) -> dict[str, Any]:
    v, lo, hi = est.interval(f, log)
    return {"value": v.tolist(), "low": lo.tolist(), "high": hi.tolist()}


def prediction_bands(cov, omega: Any) -> dict[str, Any]:
    """The bands of a :class:`ParameterCovariance` or :class:`BootstrapIntervals` at
    ``omega`` [rad/s] (n,): {"omega", "storage", "loss", "dynamic_viscosity":
    {"value", "low", "high"} (n,) [Pa, Pa, Pa·s], "zero_shear_viscosity": {...} [Pa·s],
    "mu_10": μ′(10 rad/s) {...} [Pa·s], "level", "method"}."""
    w = np.asarray(omega, float)
    law = cov.law
    return {
        "omega": w.tolist(),
        "storage": _band(cov, lambda p: moduli(law, p, w)[0]),
        "loss": _band(cov, lambda p: moduli(law, p, w)[1]),
        "dynamic_viscosity": _band(cov, lambda p: dynamic_viscosity(law, p, w)),
        "zero_shear_viscosity": _band(cov, lambda p: zero_shear_viscosity(law, p)),
        "mu_10": _band(cov, lambda p: dynamic_viscosity(law, p, 10.0)),
        "level": cov.level,
        "method": cov.method,
    }


def interval_meta(cov: ParameterCovariance) -> dict[str, Any]:
    """The covariance as a parameter file's ``[meta] covariance`` table (names, the log
    covariance row by row, σ, dof, level): a scene run with the file carries it to the band
    of its exact prediction (:func:`covariance_from_meta`)."""
    return {"names": list(cov.names), "log_covariance": np.asarray(cov.log_cov).tolist(),
            "sigma": cov.sigma, "dof": cov.dof, "level": cov.level,
            "note": "covariance of the natural logs of the free parameters; the same for the "
                    "bond law (material law / beta) and a temperature-shifted law"}


def covariance_from_meta(law: str, params: Mapping[str, Any],
                         meta: Mapping[str, Any]) -> ParameterCovariance:
    """The :class:`ParameterCovariance` of ``params`` from a ``[meta] covariance`` table
    (:func:`interval_meta`); ValueError when it does not fit the law's free parameters."""
    try:
        cov = np.asarray(meta["log_covariance"], float)
        names = list(meta["names"])
        base = ParameterCovariance(law, dict(params), names, cov, float(meta["sigma"]),
                                   int(meta["dof"]), float(meta.get("level", 0.95)))
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"[meta] covariance: {exc!r}: expected names, log_covariance, "
                         "sigma, dof") from None
    if cov.shape != (len(names), len(names)):
        raise ValueError(f"[meta] covariance: log_covariance of shape {cov.shape} for "
                         f"{len(names)} parameters")
    return base.moved_to(law, params)
