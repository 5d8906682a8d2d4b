"""What every fitter of ``tibpm calibrate`` shares (no Taichi): the fit result, the data
check, the seed's relative residuals and RMSDs, and standard errors from a Jacobian.

The cost is the seed's, Σ_i [(G'_model/G'_i − 1)² + (G''_model/G''_i − 1)²], over the m data
points; RMSDs are reported in % as sqrt(mean((G'_model/G' − 1)²)) · 100 (and the same for G'',
and over both together).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tibpm.analysis.viscoelastic import (complex_modulus, dynamic_viscosity, n_parameters,
                                         zero_shear_viscosity)
from tibpm.laws.params import plain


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
    arms : the number of Maxwell arms of a fit by arms (maxwell), else None.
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
    arms: int | None = None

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
        if self.arms is not None:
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
            raise CalibrationError(f"{name}[{i}] = {plain(v[i])!r}: data must be finite and > 0")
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
