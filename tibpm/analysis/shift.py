"""Time–temperature superposition (no Taichi): sweeps at several temperatures shifted into one
master curve at a reference temperature T_ref.

G*(ω; T) = b_T · G*_ref(a_T ω). The horizontal shift a_T is fitted freely (one log a_T per
temperature, 0 at T_ref), as WLF, log10 a_T = −C₁ (T − T_ref)/(C₂ + T − T_ref), or as
Arrhenius, ln a_T = (E_a/R)(1/T − 1/T_ref); the vertical b_T optionally (one log b_T per
temperature). The master curve the shifts are fitted against is a generalized Maxwell law on a
fixed grid of relaxation times (``per_decade`` a decade, one decade beyond the shifted data at
the start) plus k_e, its moduli solved by linear least squares on the relative residual of G′
and G″ for given shifts (variable projection); the shift parameters minimise that residual.
Their covariance is σ² (JᵀJ)⁻¹, J the Jacobian of the projected residual at the optimum,
σ² = RSS/(2m − p − n_τ − 1).
Temperatures in K.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy.optimize import least_squares

from tibpm.analysis.fit_common import CalibrationError, _check_data

__all__ = ["SHIFT_MODELS", "ShiftResult", "shift_to_master", "wlf_log10_shift",
           "arrhenius_log10_shift", "parse_temperature", "shift_factors_at"]

SHIFT_MODELS = ("free", "wlf", "arrhenius")
#: the gas constant [J/(mol K)]
GAS_CONSTANT = 8.314462618
#: relaxation times per decade of the master curve's fixed Maxwell grid
MASTER_PER_DECADE = 3.0


def wlf_log10_shift(temperature, t_ref: float, c1: float, c2: float) -> np.ndarray:
    """log10 a_T of WLF: −C₁ (T − T_ref)/(C₂ + T − T_ref) (T, T_ref, C₂ in K)."""
    d = np.asarray(temperature, float) - t_ref
    return -c1 * d / (c2 + d)


def arrhenius_log10_shift(temperature, t_ref: float, activation_energy: float) -> np.ndarray:
    """log10 a_T of Arrhenius: (E_a/R)(1/T − 1/T_ref)/ln 10 (T in K, E_a in J/mol)."""
    t = np.asarray(temperature, float)
    return activation_energy / GAS_CONSTANT * (1.0 / t - 1.0 / t_ref) / math.log(10)


@dataclass
class ShiftResult:
    """Shift factors and the master curve (SI; temperatures in K).

    temperatures (n_T,), t_ref, model; log10_a, log10_a_sd, log10_b, log10_b_sd (n_T,): the
    shifts and their 1σ; model_params {"C1", "C2 [K]"} or {"E_a [J/mol]"} (empty for free) with
    model_sd; omega, storage, loss (m,): the master curve (ω a_T, G′/b_T, G″/b_T) sorted by ω;
    rms_log: the RMS of the residual in ln G (≈ relative); dof.
    """

    temperatures: np.ndarray
    t_ref: float
    model: str
    log10_a: np.ndarray
    log10_a_sd: np.ndarray
    log10_b: np.ndarray
    log10_b_sd: np.ndarray
    model_params: dict
    model_sd: dict
    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    rms_log: float
    dof: int

    def to_dict(self) -> dict:
        return {"temperatures_K": self.temperatures.tolist(), "t_ref_K": self.t_ref,
                "model": self.model, "log10_a": self.log10_a.tolist(),
                "log10_a_sd": self.log10_a_sd.tolist(), "log10_b": self.log10_b.tolist(),
                "log10_b_sd": self.log10_b_sd.tolist(), "model_params": self.model_params,
                "model_sd": self.model_sd, "rms_log": self.rms_log, "dof": self.dof}


def _maxwell_design(w: np.ndarray, log_tau: np.ndarray, gp: np.ndarray,
                    gpp: np.ndarray) -> np.ndarray:
    """(2m, n + 1): the relative G′, G″ of unit Maxwell arms at ln τ (n,) and of k_e, at ω
    (m,) over the data G′, G″ (m,): the master curve is this matrix times the moduli."""
    x = w[:, None] * np.exp(log_tau)[None, :]
    d = 1.0 + x * x
    top = np.hstack([x * x / d, np.ones((w.size, 1))]) / gp[:, None]
    bot = np.hstack([x / d, np.zeros((w.size, 1))]) / gpp[:, None]
    return np.vstack([top, bot])


def shift_to_master(sweeps: Sequence[tuple[float, object, object, object]], t_ref: float, *,
                    model: str = "free", vertical: bool = False,
                    per_decade: float = MASTER_PER_DECADE) -> ShiftResult:
    """Shift ``sweeps`` [(T [K], ω (m_i,) [rad/s], G′, G″ [Pa]), ...] to ``t_ref`` [K].

    ``model`` "free" needs ``t_ref`` among the temperatures; "wlf" and "arrhenius" take any.
    Raises CalibrationError on bad input (naming it) or too few points for the parameters.
    """
    if model not in SHIFT_MODELS:
        raise CalibrationError(f"shift model {model!r}: expected one of {', '.join(SHIFT_MODELS)}")
    if len(sweeps) < 2:
        raise CalibrationError(f"{len(sweeps)} temperature(s): shifting needs at least 2")
    temps = np.array([float(s[0]) for s in sweeps])
    if not np.all(np.isfinite(temps) & (temps > 0)):
        raise CalibrationError(f"temperatures {temps.tolist()} K: expected finite values > 0 K")
    if np.unique(temps).size != temps.size:
        raise CalibrationError(f"temperatures {temps.tolist()} K: each must appear once")
    if not (math.isfinite(t_ref) and t_ref > 0):
        raise CalibrationError(f"reference temperature {t_ref!r} K: expected a value > 0 K")
    data = [_check_data(w, a, b) for _, w, a, b in sweeps]
    is_ref = np.isclose(temps, t_ref, rtol=0, atol=1e-9)
    if model == "free" and not np.any(is_ref):
        raise CalibrationError(f"reference temperature {t_ref:g} K is not one of the "
                               f"temperatures {temps.tolist()} K: free shifts need it measured "
                               "(or use wlf/arrhenius)")
    which = np.concatenate([np.full(d[0].size, i) for i, d in enumerate(data)])
    logw = np.log10(np.concatenate([d[0] for d in data]))
    y = np.concatenate([np.log(np.concatenate([d[1] for d in data])),
                        np.log(np.concatenate([d[2] for d in data]))])
    others = np.flatnonzero(~is_ref)

    def log_a(x):
        if model == "free":
            out = np.zeros(temps.size)
            out[others] = x[:others.size]
            return out
        if model == "wlf":
            return wlf_log10_shift(temps, t_ref, x[0], x[1])
        return arrhenius_log10_shift(temps, t_ref, x[0] * 1e5)

    n_a = others.size if model == "free" else (2 if model == "wlf" else 1)
    b_rows = others if np.any(is_ref) else np.arange(temps.size)[1:]

    def log_b(x):
        out = np.zeros(temps.size)
        if vertical:
            out[b_rows] = x[n_a:]
        return out

    gp_all = np.exp(y[:logw.size])
    gpp_all = np.exp(y[logw.size:])

    def resid(x):
        u = logw + log_a(x)[which]
        b = 10.0 ** log_b(x)[which]
        mat = _maxwell_design(10.0 ** u, log_tau, gp_all / b, gpp_all / b)
        c, *_ = np.linalg.lstsq(mat, np.ones(mat.shape[0]), rcond=None)
        return mat @ c - 1.0

    x0 = {"free": np.zeros(n_a), "wlf": np.array([8.86, 101.6]),
          "arrhenius": np.array([1.0])}[model]
    if model == "free":   # a start from the overlap of neighbouring sweeps' G″ levels
        x0 = np.array([_overlap_start(data[i], data[int(np.argmax(is_ref))]) for i in others])
    x0 = np.concatenate([x0, np.zeros(b_rows.size if vertical else 0)])
    u0 = logw + log_a(x0)[which]
    log_tau = -np.arange(u0.max() + 1.0, u0.min() - 1.0, -1.0 / per_decade) * np.log(10)
    n_par = x0.size + log_tau.size + 1
    if y.size <= n_par:
        raise CalibrationError(f"{y.size // 2} point(s) at {temps.size} temperatures are too "
                               f"few for {x0.size} shift parameters and a master curve of "
                               f"{log_tau.size} relaxation times")
    sol = least_squares(resid, x0, method="lm", xtol=1e-12, ftol=1e-12)
    r = resid(sol.x)
    dof = y.size - n_par
    s2 = float(r @ r) / dof
    jac = sol.jac
    cov = np.linalg.pinv(jac.T @ jac) * s2
    gj = np.empty((temps.size, sol.x.size))       # ∂ log10 a_T / ∂x
    for i in range(sol.x.size):
        h = 1e-6 * max(1.0, abs(sol.x[i]))
        hi, lo = sol.x.copy(), sol.x.copy()
        hi[i] += h
        lo[i] -= h
        gj[:, i] = (log_a(hi) - log_a(lo)) / (2 * h)
    la, lb = log_a(sol.x), log_b(sol.x)
    la_sd = np.sqrt(np.maximum(np.einsum("ti,ij,tj->t", gj, cov, gj), 0.0))
    lb_sd = np.zeros(temps.size)
    if vertical:
        lb_sd[b_rows] = np.sqrt(np.maximum(np.diag(cov)[n_a:], 0.0))
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    if model == "wlf":
        mp, msd = {"C1": sol.x[0], "C2 [K]": sol.x[1]}, {"C1": sd[0], "C2 [K]": sd[1]}
    elif model == "arrhenius":
        mp, msd = {"E_a [J/mol]": sol.x[0] * 1e5}, {"E_a [J/mol]": sd[0] * 1e5}
    else:
        mp, msd = {}, {}
    w_master = 10.0 ** (logw + la[which])
    bscale = 10.0 ** lb[which]
    order = np.argsort(w_master, kind="stable")
    gp = np.concatenate([d[1] for d in data]) / bscale
    gpp = np.concatenate([d[2] for d in data]) / bscale
    return ShiftResult(temps, float(t_ref), model, la, la_sd, lb, lb_sd,
                       {k: float(v) for k, v in mp.items()}, {k: float(v) for k, v in msd.items()},
                       w_master[order], gp[order], gpp[order],
                       float(np.sqrt(np.mean(r ** 2))), dof)


def _overlap_start(sweep, ref) -> float:
    """A start for log10 a_T of ``sweep`` against ``ref``: the shift that lines up their
    G″ at a common level (log-interpolated), 0 when the levels do not overlap."""
    w, _, gpp = sweep
    wr, _, gppr = ref
    level = np.clip(np.median(np.log(gpp)), np.log(gppr).min(), np.log(gppr).max())
    order_r, order = np.argsort(np.log(gppr)), np.argsort(np.log(gpp))
    lw_ref = np.interp(level, np.log(gppr)[order_r], np.log10(wr)[order_r])
    lw = np.interp(level, np.log(gpp)[order], np.log10(w)[order])
    return float(lw_ref - lw)


def parse_temperature(text: Any, what: str = "temperature") -> float:
    """A temperature with its unit stated, "150 C" / "150 °C" or "423.15 K", in K
    (CalibrationError naming ``what`` and the value otherwise, a bare number included)."""
    parts = str(text).replace("°", " ").split()
    units = {"C": 273.15, "K": 0.0}
    if isinstance(text, (int, float)) or len(parts) != 2 or parts[1] not in units:
        raise CalibrationError(f"{what} = {text!r}: expected a number and its unit, "
                               "e.g. '150 C' or '423.15 K'")
    try:
        value = float(parts[0]) + units[parts[1]]
    except ValueError:
        raise CalibrationError(f"{what} = {text!r}: {parts[0]!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise CalibrationError(f"{what} = {text!r}: expected a temperature above 0 K")
    return value


def shift_factors_at(shift: dict, temperature: float) -> tuple[float, float]:
    """(a_T, b_T) at ``temperature`` [K] from a master-curve fit ``shift``
    (:meth:`ShiftResult.to_dict`, as a parameter file's ``[meta] shift``): a_T by its WLF or
    Arrhenius parameters, or (free shifts) log10 a_T interpolated linearly in T between the
    measured temperatures; log10 b_T interpolated likewise. Only within the measured range
    (CalibrationError naming the range otherwise)."""
    temps = np.asarray(shift["temperatures_K"], float)
    lo, hi = float(temps.min()), float(temps.max())
    if not (lo - 1e-9 <= temperature <= hi + 1e-9):
        raise CalibrationError(f"temperature {temperature:g} K ({temperature - 273.15:g} C) is "
                               f"outside the fitted range {lo:g}-{hi:g} K "
                               f"({lo - 273.15:g}-{hi - 273.15:g} C) of the master curve")
    order = np.argsort(temps)
    t_ref, model, mp = float(shift["t_ref_K"]), shift["model"], shift["model_params"]
    if model == "wlf":
        log_a = float(wlf_log10_shift(temperature, t_ref, mp["C1"], mp["C2 [K]"]))
    elif model == "arrhenius":
        log_a = float(arrhenius_log10_shift(temperature, t_ref, mp["E_a [J/mol]"]))
    else:
        log_a = float(np.interp(temperature, temps[order], np.asarray(shift["log10_a"])[order]))
    log_b = float(np.interp(temperature, temps[order], np.asarray(shift["log10_b"])[order]))
    return 10.0 ** log_a, 10.0 ** log_b
