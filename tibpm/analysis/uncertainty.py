"""Uncertainty of a fitted law (no Taichi): the parameters' covariance from the Jacobian at
the optimum, carried to μ′(ω), η₀, G′(ω), G″(ω) as confidence bands by the delta method.

The fit minimises the relative residuals r = [G′_model/G′ − 1, G″_model/G″ − 1] (2m,)
(:func:`tibpm.analysis.fit_common.residuals`). With x = log of the nonzero parameters (p,),
J = ∂r/∂x (central differences at the optimum), σ² = rᵀr / (2m − p) estimates the data's
relative noise and cov(x) = σ² (JᵀJ)⁺. A derived quantity q has var(log q) = gᵀ cov g with
g = ∂ log q/∂x, and its interval is q · exp(± t · sd), t Student's quantile at 2m − p degrees
of freedom (the σ² is estimated from the same data). Parameters that come out exactly 0 (an
NNLS k_e) are held, not varied. This is the linearised (Jacobian) covariance, not a bootstrap.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np
from scipy.stats import t as student_t

from tibpm.analysis.fit_common import residuals
from tibpm.analysis.viscoelastic import dynamic_viscosity, moduli, zero_shear_viscosity
from tibpm.laws.registry import law_class

__all__ = ["ParameterCovariance", "parameter_covariance", "prediction_bands"]

#: central-difference step in log parameter
LOG_STEP = 1e-6


@dataclass
class ParameterCovariance:
    """The linearised covariance of a fit.

    law, params: the fitted law and parameters (SI); names: "k[0]", ..., one per free
    parameter; log_cov: (p, p) covariance of their natural logs; sigma: the relative noise
    estimate sqrt(rᵀr/dof); dof: 2m − p; level: the confidence level of the intervals.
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

    def interval(self, quantity: Callable[[dict], Any]) -> tuple[np.ndarray, np.ndarray,
                                                                 np.ndarray]:
        """(value, low, high) of ``quantity(params)`` (> 0, scalar or array) at ``level``."""
        x0 = _log_vector(self.law, self.params)
        q0 = np.asarray(quantity(self.params), float)
        grad = np.empty((x0.size,) + q0.shape)
        for i in range(x0.size):
            hi, lo = x0.copy(), x0.copy()
            hi[i] += LOG_STEP
            lo[i] -= LOG_STEP
            grad[i] = (np.log(np.asarray(quantity(_params_of(self.law, self.params, hi))))
                       - np.log(np.asarray(quantity(_params_of(self.law, self.params, lo))))
                       ) / (2 * LOG_STEP)
        g = grad.reshape(x0.size, -1)
        sd = np.sqrt(np.maximum(np.einsum("ik,ij,jk->k", g, self.log_cov, g), 0.0))
        sd = sd.reshape(q0.shape)
        f = np.exp(self.t_factor * sd)
        return q0, q0 / f, q0 * f

    def parameter_intervals(self) -> dict[str, tuple[float, float, float]]:
        """{name: (value, low, high)} of every free parameter at ``level``."""
        x0 = _log_vector(self.law, self.params)
        sd = np.sqrt(np.maximum(np.diag(self.log_cov), 0.0))
        f = np.exp(self.t_factor * sd)
        return {n: (float(np.exp(v)), float(np.exp(v) / fi), float(np.exp(v) * fi))
                for n, v, fi in zip(self.names, x0, f)}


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


def parameter_covariance(law: str, params: Mapping[str, Any], omega: Any, gp: Any, gpp: Any,
                         level: float = 0.95) -> ParameterCovariance:
    """The linearised covariance of ``params`` fitted to G′, G″ [Pa] at ω [rad/s] (m,)."""
    params = dict(params)
    names = [n if i is None else f"{n}[{i}]" for n, i in _free(law, params)]
    x0 = _log_vector(law, params)
    r0 = residuals(law, params, omega, gp, gpp)
    jac = np.empty((r0.size, x0.size))
    for i in range(x0.size):
        hi, lo = x0.copy(), x0.copy()
        hi[i] += LOG_STEP
        lo[i] -= LOG_STEP
        jac[:, i] = (residuals(law, _params_of(law, params, hi), omega, gp, gpp)
                     - residuals(law, _params_of(law, params, lo), omega, gp, gpp)) / (2 * LOG_STEP)
    dof = r0.size - x0.size
    if dof <= 0:
        cov = np.full((x0.size, x0.size), np.inf)
        return ParameterCovariance(law, params, names, cov, float("nan"), dof, level)
    s2 = float(r0 @ r0) / dof
    u, s, vt = np.linalg.svd(jac, full_matrices=False)
    keep = s > s[0] * 1e-12 if s.size else s.astype(bool)
    cov = (vt[keep].T / s[keep] ** 2) @ vt[keep] * s2
    return ParameterCovariance(law, params, names, cov, float(np.sqrt(s2)), dof, level)


def prediction_bands(cov: ParameterCovariance, omega: Any) -> dict[str, Any]:
    """The bands at ``omega`` [rad/s] (n,): {"omega", "storage", "loss", "dynamic_viscosity":
    {"value", "low", "high"} (n,) [Pa, Pa, Pa·s], "zero_shear_viscosity": {...} [Pa·s],
    "mu_10": μ′(10 rad/s) {...} [Pa·s], "level", "method"}."""
    w = np.asarray(omega, float)
    law = cov.law

    def band(f):
        v, lo, hi = cov.interval(f)
        return {"value": v.tolist(), "low": lo.tolist(), "high": hi.tolist()}

    return {
        "omega": w.tolist(),
        "storage": band(lambda p: moduli(law, p, w)[0]),
        "loss": band(lambda p: moduli(law, p, w)[1]),
        "dynamic_viscosity": band(lambda p: dynamic_viscosity(law, p, w)),
        "zero_shear_viscosity": band(lambda p: zero_shear_viscosity(law, p)),
        "mu_10": band(lambda p: dynamic_viscosity(law, p, 10.0)),
        "level": cov.level,
        "method": "linearised covariance from the Jacobian at the optimum, "
                  f"Student t at {cov.dof} degrees of freedom",
    }
