"""Calibration on time-domain data: stress relaxation G(t) or E(t), creep J(t), and the
force–time curve of a compression-then-hold test (a texture analyser's) (no Taichi).

The generalized Maxwell law G(t) = k_e + Σ k_i exp(−t/τ_i) is fitted by the same variable
projection as the frequency-domain fit (:mod:`tibpm.analysis.frequency_fit`): for relaxation
times log τ the moduli (k_i, k_e) ≥ 0 are the non-negative least-squares optimum, and log τ
is found by ``least_squares`` from the same start spectra. What differs is the design matrix:

* relaxation data: the columns are exp(−t/τ_i) (and 1 for k_e), residuals relative to G(t);
* a force curve F(t) at a strain history ε(t) = u(t)/H (plate displacement u, sample height
  H; σ = F/A, A the contact area): the columns are the stress of a unit Maxwell arm driven by
  ε(t), exact for ε linear between samples (dσ_i/dt = k_i ε̇ − σ_i/τ_i), and ε(t) for k_e;
  residuals relative to max |σ|;
* creep data J(t): no linear form; the Maxwell parameters are fitted to J(t) directly
  (:func:`tibpm.analysis.viscoelastic.creep_compliance`), started from the relaxation fit of
  1/J(t).

Tensile data (E(t), a force curve) give the tensile law; ``shear_params`` divides by
2(1 + ν) (ν = 0.5: incompressible, E = 3G).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from tibpm.analysis.fit_arms import _maxwell_fixed, _Projection
from tibpm.analysis.fit_common import CalibrationError
from tibpm.analysis.rheocolumns import RheoDataError, split_label, unit_factor
from tibpm.analysis.viscoelastic import (check_params, creep_compliance, dynamic_viscosity,
                                         relaxation_modulus)
from tibpm.laws.params import plain

__all__ = ["TimeData", "TimeFit", "read_time_data", "fit_relaxation", "fit_creep",
           "fit_force_curve", "ramp_hold_displacement", "force_of_law", "time_residuals"]

MAX_ARMS = 6
#: the law every time-domain fit writes (generalized Maxwell arms)
FITTED_LAW = "maxwell"
#: a force curve is fitted on at most about this many of its samples (the arm stresses are
#: computed on every sample; the residuals taken at these)
FORCE_FIT_ROWS = 800


# --------------------------------------------------------------------------- data
@dataclass
class TimeData:
    """Time-domain data in SI units, sorted by time.

    kind: "relaxation" (value: G(t) or E(t) [Pa]), "creep" (J(t) or D(t) [1/Pa]) or "force"
    (F(t) [N], with ``displacement`` u(t) [m] when the file has it); modulus: "G" (shear) or
    "E" (tensile); time, value, displacement: shape (m,).
    """

    kind: str
    modulus: str
    time: np.ndarray
    value: np.ndarray
    displacement: np.ndarray | None = None
    source: str = ""
    meta: dict = field(default_factory=dict)


_NAMES = {  # normalised name -> (kind, modulus, unit quantity)
    **{n: ("time", "", "time") for n in ("t", "time", "steptime", "testtime")},
    **{n: ("relaxation", "G", "modulus") for n in ("g(t)", "g", "grelax", "relaxationmodulus",
                                                   "shearrelaxationmodulus", "gt")},
    **{n: ("relaxation", "E", "modulus") for n in ("e(t)", "e", "erelax", "erelaxation",
                                                   "tensilerelaxationmodulus", "et")},
    **{n: ("creep", "G", "compliance") for n in ("j(t)", "j", "creepcompliance", "jt",
                                                 "shearcreepcompliance")},
    **{n: ("creep", "E", "compliance") for n in ("d(t)", "d", "tensilecreepcompliance", "dt")},
    **{n: ("force", "E", "force") for n in ("f", "force", "normalforce", "load", "f(t)")},
    **{n: ("displacement", "", "length") for n in ("u", "distance", "displacement",
                                                   "position", "deformation", "travel")},
}
_DEFAULT_UNIT = {"time": "s", "modulus": "Pa", "compliance": "1/Pa", "force": "N",
                 "length": "m"}


def _column(label: str):
    name, unit = split_label(label)
    key = name.lower().replace(" ", "").replace("_", "").replace("-", "")
    if key == "relaxationmodulus" or key.endswith("relaxationmodulus"):
        key = "relaxationmodulus"
    return _NAMES.get(key), unit


def read_time_data(path: str | os.PathLike) -> TimeData:
    """Read a time-domain table: a header naming ``time`` and one of the relaxation modulus
    (``relaxation_modulus [Pa]``, ``G(t) [kPa]``, ``E(t) [MPa]``), the creep compliance
    (``creep_compliance [1/Pa]``, ``J(t) [1/kPa]``) or the force (``force [N]``, with
    ``distance [mm]`` optionally), units in the header or a units row below it. Raises
    :class:`RheoDataError` naming the file and line."""
    from tibpm.analysis.rheodata import _delimiter, _read_lines, _split, _split_header, _to_float

    path = os.fspath(path)
    lines = _read_lines(path)
    cols, units, rows, header_line = None, {}, [], None
    for n, line in enumerate(lines, 1):
        s = line.strip()
        if not s or s.startswith(("#", "%", "!")):
            continue
        delim = _delimiter(line)
        fields = _split(line, delim)
        if cols is None:
            found = {}
            for i, label in enumerate(_split_header(line, delim)):
                what, unit = _column(label)
                if what is not None and what[0] not in found:
                    found[what[0]] = (i, what, unit)
            quantity = [k for k in ("relaxation", "creep", "force") if k in found]
            if "time" not in found or not quantity:
                raise RheoDataError(
                    f"{path}: line {n}: expected a header naming time [s] and one of "
                    "relaxation_modulus / G(t) / E(t) [Pa], creep_compliance / J(t) [1/Pa] or "
                    f"force [N] (with distance [m]), got {s[:80]!r}")
            cols = {k: found[k] for k in ("time", quantity[0], "displacement") if k in found}
            header_line = n
            continue
        try:
            values = [_to_float(fields[i], delim != ",") for i, _, _ in cols.values()]
        except (ValueError, IndexError):
            if not rows and not units:  # the line under the header: a units row
                units = {k: (fields[i].strip("[]() ") if i < len(fields) else "")
                         for k, (i, _, _) in cols.items()}
                continue
            raise RheoDataError(f"{path}: line {n}: expected numbers in columns "
                                f"{', '.join(str(i + 1) for i, _, _ in cols.values())}, "
                                f"got {s[:80]!r}") from None
        rows.append((n, values))
    if cols is None or not rows:
        raise RheoDataError(f"{path}: no header and data rows found")
    data = np.array([v for _, v in rows], float)
    factors = []
    for k, (i, what, unit) in cols.items():
        unit = unit or units.get(k) or None
        factors.append(unit_factor(what[2], unit, f"{path}: column {i + 1}") or 1.0)
    data = data * np.array(factors)
    kinds = list(cols)
    order = np.argsort(data[:, 0], kind="stable")
    data = data[order]
    what = cols[kinds[1]][1]
    return TimeData(kind=what[0], modulus=what[1], time=data[:, 0], value=data[:, 1],
                    displacement=data[:, 2] if "displacement" in cols else None, source=path,
                    meta={"lines": [rows[j][0] for j in order], "header_line": header_line})


# --------------------------------------------------------------------------- result
@dataclass
class TimeFit:
    """A generalized Maxwell fit to time-domain data (SI units).

    params: the fitted law for the data's modulus (``modulus`` "G" or "E"); shear_params: the
    shear law (E divided by 2(1 + ν)); rmsd_pct: RMSD of the residuals in % (relative to the
    data for G(t) and J(t), to max |σ| for a force curve); auto: RMSD by arm count tried.
    """

    kind: str
    modulus: str
    params: dict
    shear_params: dict
    rmsd_pct: float
    poisson_ratio: float
    auto: list = field(default_factory=list)

    def dynamic_viscosity(self, omega) -> np.ndarray:
        """μ′(ω) = G″(ω)/ω of the shear law [Pa·s]."""
        return dynamic_viscosity("maxwell", self.shear_params, omega)

    @property
    def viscosity_sum(self) -> float:
        """Σ μ_i of the shear law [Pa·s] (the zero-shear viscosity)."""
        return float(np.sum(self.shear_params["mu"]))


def _shear(params: dict, modulus: str, nu: float) -> dict:
    if modulus == "G":
        return dict(params)
    f = 1.0 / (2.0 * (1.0 + nu))
    return {"k": [k * f for k in params["k"]], "mu": [m * f for m in params["mu"]],
            "k_e": params["k_e"] * f}


# --------------------------------------------------------------------------- projections
class _RelaxationProjection(_Projection):
    """Variable projection on G(t): columns exp(−t/τ_i)/G (and 1/G for k_e), target 1."""

    def __init__(self, t: np.ndarray, g: np.ndarray, fit_k_e: bool):
        super().__init__(t, g, g, fit_k_e)
        self.b = np.ones(t.size)

    def design(self, theta):
        t, g = self.w, self.gp
        x = t[:, None] / np.exp(theta)[None, :]
        e = np.exp(-x)
        mat, dmat = e / g[:, None], x * e / g[:, None]
        if self.fit_k_e:
            mat = np.hstack([mat, (1.0 / g)[:, None]])
        return mat, dmat


def _arm_stress(t: np.ndarray, strain: np.ndarray, tau: float):
    """(σ, dσ/dlog τ) of a unit Maxwell arm (k = 1 Pa, τ s) driven by ``strain`` (m,), linear
    between the samples t (m,), at rest before t[0]: exact exponential update per interval."""
    h = np.diff(t)
    rate = np.diff(strain) / h
    a = np.exp(-h / tau)
    u = rate * tau * (1.0 - a)
    if np.allclose(h, h[0], rtol=1e-9, atol=0):
        s = np.concatenate([[0.0], lfilter([1.0], [1.0, -a[0]], u)])
        v = s[:-1] * a * h / tau + rate * tau * (1.0 - a) - rate * a * h
        ds = np.concatenate([[0.0], lfilter([1.0], [1.0, -a[0]], v)])
        return s, ds
    s, ds = np.zeros(t.size), np.zeros(t.size)
    for n in range(h.size):
        s[n + 1] = a[n] * s[n] + u[n]
        ds[n + 1] = (a[n] * ds[n] + s[n] * a[n] * h[n] / tau + rate[n] * tau * (1 - a[n])
                     - rate[n] * a[n] * h[n])
    return s, ds


class _ForceProjection(_Projection):
    """Variable projection on σ(t) = F/A: columns the unit-arm stresses (and ε for k_e),
    all over max |σ|, target σ/max |σ|."""

    def __init__(self, t: np.ndarray, strain: np.ndarray, stress: np.ndarray, fit_k_e: bool,
                 max_rows: int = FORCE_FIT_ROWS):
        super().__init__(t, stress, stress, fit_k_e)
        self.strain, self.scale = strain, float(np.max(np.abs(stress)))
        self.rows = _spread_rows(t, max_rows)
        self.b = stress[self.rows] / self.scale

    def design(self, theta):
        cols = [_arm_stress(self.w, self.strain, float(np.exp(th))) for th in theta]
        mat = np.stack([c[0][self.rows] for c in cols], axis=1) / self.scale
        dmat = np.stack([c[1][self.rows] for c in cols], axis=1) / self.scale
        if self.fit_k_e:
            mat = np.hstack([mat, (self.strain[self.rows] / self.scale)[:, None]])
        return mat, dmat


def _spread_rows(t: np.ndarray, n: int) -> np.ndarray:
    """At most about ``n`` sample indices, half evenly spread in time and half evenly in log
    time (the fast decays right after the ramp), the first and last included."""
    if t.size <= n:
        return np.arange(t.size)
    even = np.linspace(0, t.size - 1, n // 2).round().astype(int)
    positive = t[t > 0]
    logs = np.searchsorted(t, np.geomspace(positive[0], t[-1], n // 2))
    return np.unique(np.concatenate([even, np.clip(logs, 0, t.size - 1)]))


def _fit_projection(proj, t: np.ndarray, arms, fit_k_e: bool, n_starts: int, seed: int,
                    auto_rtol: float = 0.1, auto_atol_pct: float = 0.02):
    """(params, RMSD %, auto table) of the best fit with ``arms`` arms or "auto"."""
    positive = t[t > 0]
    data_lo, data_hi = math.log(positive.min()), math.log(t.max())
    lo, hi = data_lo - math.log(10), data_hi + math.log(10)
    rng = np.random.default_rng(seed)
    limit = (t.size - int(fit_k_e)) // 2
    if arms == "auto" and limit < 1:
        raise CalibrationError(f"{t.size} data point(s) are fewer than the {2 + int(fit_k_e)} "
                               "parameters of one Maxwell arm" + (" and k_e" if fit_k_e else ""))
    counts = [int(arms)] if arms != "auto" else range(1, min(MAX_ARMS, limit) + 1)
    if arms != "auto" and 2 * int(arms) + int(fit_k_e) > t.size:
        raise CalibrationError(f"{t.size} data point(s) are fewer than the "
                               f"{2 * int(arms) + int(fit_k_e)} parameters of {arms} arm(s)")
    table, best, prev = [], None, None
    for n in counts:
        theta, _, _ = _maxwell_fixed(proj, n, lo, hi, rng, n_starts, prev, data_lo, data_hi)
        rmsd = float(np.sqrt(np.mean(proj.fun(theta) ** 2)) * 100)
        table.append({"arms": n, "rmsd_pct": rmsd})
        if arms == "auto" and best is not None and \
                best[1] - rmsd <= max(auto_atol_pct, auto_rtol * rmsd):
            break
        best, prev = (theta, rmsd), theta
    theta, rmsd = best
    c = proj.solve(theta)[2]
    tau, k = np.exp(theta), c[: theta.size]
    keep = k > 0
    order = np.argsort(tau[keep])
    params = check_params("maxwell", {
        "k": k[keep][order].tolist(), "mu": (k[keep] * tau[keep])[order].tolist(),
        "k_e": float(c[theta.size]) if fit_k_e else 0.0})
    return params, rmsd, table


# --------------------------------------------------------------------------- fits
def _checked(t, y, what: str) -> tuple[np.ndarray, np.ndarray]:
    t, y = np.asarray(t, float).ravel(), np.asarray(y, float).ravel()
    if t.size != y.size:
        raise CalibrationError(f"time and {what} have different lengths: {t.size}, {y.size}")
    bad = ~(np.isfinite(t) & np.isfinite(y) & (t >= 0))
    if np.any(bad):
        i = int(np.argmax(bad))
        raise CalibrationError(f"row {i}: time = {plain(t[i])!r}, {what} = {plain(y[i])!r}: "
                               "need finite "
                               "values and time ≥ 0")
    order = np.argsort(t, kind="stable")
    return t[order], y[order]


def fit_relaxation(t, g, arms: int | str = "auto", *, modulus: str = "G",
                   poisson_ratio: float = 0.5, fit_k_e: bool = True, n_starts: int = 8,
                   seed: int = 0) -> TimeFit:
    """Fit a generalized Maxwell law to a relaxation modulus: t (m,) [s], g (m,) [Pa], G(t)
    (``modulus="G"``) or E(t) (``"E"``)."""
    t, g = _checked(t, g, "relaxation modulus")
    if np.any(g <= 0):
        raise CalibrationError("the relaxation modulus must be > 0 at every time")
    params, rmsd, table = _fit_projection(_RelaxationProjection(t, g, fit_k_e), t, arms,
                                          fit_k_e, n_starts, seed)
    return TimeFit("relaxation", modulus, params, _shear(params, modulus, poisson_ratio), rmsd,
                   poisson_ratio, table)


def fit_creep(t, j, arms: int | str = "auto", *, modulus: str = "G", poisson_ratio: float = 0.5,
              n_starts: int = 8, seed: int = 0) -> TimeFit:
    """Fit a generalized Maxwell law to a creep compliance: t (m,) [s], j (m,) [1/Pa]. Starts
    from the relaxation fit of 1/J(t), then fits log k_i, log τ_i, k_e to J(t) itself."""
    t, j = _checked(t, j, "creep compliance")
    if np.any(j <= 0):
        raise CalibrationError("the creep compliance must be > 0 at every time")
    start = fit_relaxation(t, 1.0 / j, arms, n_starts=n_starts, seed=seed)
    p0 = start.params
    n = len(p0["k"])
    x0 = np.concatenate([np.log(p0["k"]), np.log(np.array(p0["mu"]) / np.array(p0["k"])),
                         [math.log(max(p0["k_e"], 1e-12 * sum(p0["k"])))]])

    def unpack(x):
        k, tau = np.exp(x[:n]), np.exp(x[n:2 * n])
        return {"k": k.tolist(), "mu": (k * tau).tolist(), "k_e": float(math.exp(x[-1]))}

    def resid(x):
        try:
            return creep_compliance("maxwell", unpack(x), t) / j - 1.0
        except ValueError:  # arms merged to one τ or a root not bracketed: a poor point
            return np.full(t.size, 1e3)

    sol = least_squares(resid, x0, method="trf", xtol=1e-12, ftol=1e-14, max_nfev=2000)
    params = check_params("maxwell", unpack(sol.x))
    rmsd = float(np.sqrt(np.mean(resid(sol.x) ** 2)) * 100)
    return TimeFit("creep", modulus, params, _shear(params, modulus, poisson_ratio), rmsd,
                   poisson_ratio, start.auto)


def ramp_hold_displacement(t, plate_speed: float, ramp_time: float) -> np.ndarray:
    """Plate displacement u(t) = v·min(t, t_ramp) [m] of a compression at ``plate_speed``
    [m/s] from t = 0 to ``ramp_time`` [s], then held."""
    return plate_speed * np.clip(np.asarray(t, float), 0.0, ramp_time)


def force_of_law(params: dict, t, displacement, height: float, area: float) -> np.ndarray:
    """Force F(t) [N] of a sample of ``height`` [m] and contact ``area`` [m²] whose tensile
    relaxation modulus is the maxwell law ``params``, under plate displacement u(t) [m]
    (linear between the samples t [s], at rest before t[0])."""
    t = np.asarray(t, float)
    strain = np.asarray(displacement, float) / height
    p = check_params("maxwell", params)
    sigma = p["k_e"] * strain
    for k, mu in zip(p["k"], p["mu"]):
        sigma = sigma + k * _arm_stress(t, strain, mu / k)[0]
    return sigma * area


def fit_force_curve(t, force, *, height: float, area: float, displacement=None,
                    plate_speed: float | None = None, ramp_time: float | None = None,
                    arms: int | str = "auto", poisson_ratio: float = 0.5, fit_k_e: bool = True,
                    n_starts: int = 4, seed: int = 0) -> TimeFit:
    """Fit the tensile generalized Maxwell law E(t) to a compression-then-hold force curve.

    t (m,) [s] from the first contact (u = 0); force (m,) [N] (compressive positive);
    height [m] and area [m²] of the sample; the plate displacement u(t) [m] either given
    (``displacement``) or a ramp at ``plate_speed`` [m/s] for ``ramp_time`` [s], then held.
    """
    t, f = _checked(t, force, "force")
    for name, v in (("height", height), ("area", area)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise CalibrationError(f"{name} = {plain(v)!r}: expected a finite number > 0 (m, m²)")
    if displacement is None:
        if plate_speed is None or ramp_time is None:
            raise CalibrationError("give the displacement u(t), or plate_speed and ramp_time")
        displacement = ramp_hold_displacement(t, plate_speed, ramp_time)
    u = np.asarray(displacement, float).ravel()
    if u.size != t.size:
        raise CalibrationError(f"displacement has {u.size} values for {t.size} times")
    proj = _ForceProjection(t, u / height, f / area, fit_k_e)
    params, rmsd, table = _fit_projection(proj, t, arms, fit_k_e, n_starts, seed)
    return TimeFit("force", "E", params, _shear(params, "E", poisson_ratio), rmsd,
                   poisson_ratio, table)


def fit_time_data(data: TimeData, **kwargs: Any) -> TimeFit:
    """Fit what a :func:`read_time_data` table holds (force curves need ``height``, ``area``
    and, without a distance column, ``plate_speed`` and ``ramp_time``)."""
    if data.kind == "relaxation":
        return fit_relaxation(data.time, data.value, modulus=data.modulus, **kwargs)
    if data.kind == "creep":
        return fit_creep(data.time, data.value, modulus=data.modulus, **kwargs)
    return fit_force_curve(data.time, data.value, displacement=data.displacement, **kwargs)


def time_residuals(data: TimeData, poisson_ratio: float = 0.5, *, height: float | None = None,
                   area: float | None = None, plate_speed: float | None = None,
                   ramp_time: float | None = None, **_: Any):
    """(resid, rows) of the residuals a fit of ``data`` minimises, as a function of the
    *shear* law (maxwell params, SI; tensile data's law is 2(1 + ν) times it): G_model/G − 1
    of a relaxation (m,), J_model/J − 1 of a creep (m,), (σ_model − σ)/max |σ| of a force
    curve at its fitted samples (≤ about FORCE_FIT_ROWS); rows (n,) the data row of each (for
    :func:`tibpm.analysis.uncertainty.bootstrap_fits`). The keywords are those of
    :func:`fit_time_data` (others ignored)."""
    tensile = 2.0 * (1.0 + poisson_ratio) if data.modulus == "E" else 1.0

    def law(p):
        return {"k": [k * tensile for k in p["k"]], "mu": [m * tensile for m in p["mu"]],
                "k_e": p["k_e"] * tensile}

    if data.kind in ("relaxation", "creep"):
        t, y = _checked(data.time, data.value, data.kind)
        model = relaxation_modulus if data.kind == "relaxation" else creep_compliance

        def resid(p):
            try:
                return model("maxwell", law(p), t) / y - 1.0
            except ValueError:   # a creep root not bracketed far from the fit: a poor point
                return np.full(t.size, 1e3)
        return resid, np.arange(t.size)
    t, f = _checked(data.time, data.value, "force")
    u = data.displacement if data.displacement is not None else \
        ramp_hold_displacement(t, plate_speed, ramp_time)
    rows = _spread_rows(t, FORCE_FIT_ROWS)
    stress = f / area
    scale = float(np.max(np.abs(stress)))

    def resid(p):
        return (force_of_law(law(p), t, u, height, area)[rows] / area - stress[rows]) / scale
    return resid, np.arange(rows.size)
