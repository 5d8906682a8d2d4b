"""Relaxation spectrum and arm count from oscillatory data (no Taichi).

**Continuous spectrum H(τ)** [Pa] on a log-τ grid τ_j (n,):
G′(ω) = G_e + ∫ H(τ) ω²τ²/(1 + ω²τ²) d ln τ, G″(ω) = ∫ H(τ) ωτ/(1 + ω²τ²) d ln τ,
discretised by the trapezoidal rule in ln τ. H ≥ 0 and G_e ≥ 0 minimise the Tikhonov
functional ‖A h − 1‖² + λ² ‖L h‖², A the relative design (each row over its datum, so the
residual is G_model/G − 1 as in the fits), L the second difference of H along ln τ (a smooth
spectrum is preferred), solved as one non-negative least-squares problem.

**The regularisation rule** is generalised cross-validation (GCV): λ minimises
GCV(λ) = N ‖A h_λ − 1‖² / (N − tr H_λ)², N = 2m, with the influence matrix
H_λ = A_F (A_Fᵀ A_F + λ² L_Fᵀ L_F)⁻¹ A_Fᵀ on the free set F (the unknowns the non-negativity
leaves > 0), over a log grid of λ.

**Arm count** by an information criterion: generalized Maxwell fits with N = 1 … N_max arms
(+ k_e), p = 2N + 1 parameters, n = 2m relative residuals, RSS floored at n ε² (ε the data's
relative resolution, default 1e-6: noise-free data carry their rounding):
AIC = n ln(RSS/n) + 2p, BIC = n ln(RSS/n) + p ln n; the smallest N of minimal criterion is
recommended.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import nnls

from tibpm.analysis.fit_common import CalibrationError, _check_data
from tibpm.laws.params import plain

__all__ = ["Spectrum", "relaxation_spectrum", "spectrum_peaks", "arm_count_criterion",
           "INFORMATION_CRITERIA"]

INFORMATION_CRITERIA = ("bic", "aic")
#: relative resolution of the data assumed by the arm-count criterion (RSS floor)
DATA_RESOLUTION = 1e-6


@dataclass
class Spectrum:
    """A regularised spectrum: tau (n,) [s], H (n,) [Pa] (per unit ln τ), g_e [Pa] (the
    equilibrium modulus), lam (the chosen λ), rule, lambdas / gcv (the scanned λ and GCV(λ)),
    rmsd_pct (overall relative RMSD of the fit to G′, G″), peaks: τ [s] of H's local maxima
    (log-parabola refined), omega_range (the data's ω [rad/s])."""

    tau: np.ndarray
    H: np.ndarray
    g_e: float
    lam: float
    rule: str
    lambdas: np.ndarray
    gcv: np.ndarray
    rmsd_pct: float
    omega_range: tuple[float, float]
    peaks: list = field(default_factory=list)

    def moduli(self, omega: Any) -> tuple[np.ndarray, np.ndarray]:
        """(G′, G″) [Pa] of the spectrum at ω [rad/s]."""
        w = np.asarray(omega, float)
        kp, kpp = _kernels(w, self.tau)
        return self.g_e + kp @ self.H, kpp @ self.H

    def to_dict(self) -> dict[str, Any]:
        return {"tau_s": self.tau.tolist(), "H_Pa": self.H.tolist(), "g_e_Pa": self.g_e,
                "lambda": self.lam, "rule": self.rule, "lambdas": self.lambdas.tolist(),
                "gcv": self.gcv.tolist(), "rmsd_pct": self.rmsd_pct,
                "peaks_tau_s": list(self.peaks), "omega_range": list(self.omega_range),
                "definition": "G'(w) = g_e + int H(tau) (w tau)^2/(1+(w tau)^2) dln tau, "
                              "G''(w) = int H(tau) w tau/(1+(w tau)^2) dln tau"}


def _kernels(w: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(m, n) trapezoid-weighted kernels of G′ and G″ on the ln τ grid ``tau``."""
    x = w[:, None] * tau[None, :]
    d = 1.0 + x * x
    lt = np.log(tau)
    wt = np.empty(tau.size)
    wt[1:-1] = (lt[2:] - lt[:-2]) / 2
    wt[0], wt[-1] = (lt[1] - lt[0]) / 2, (lt[-1] - lt[-2]) / 2
    return x * x / d * wt, x / d * wt


def _solve(a: np.ndarray, reg: np.ndarray, lam: float) -> np.ndarray:
    big = np.vstack([a, lam * reg])
    rhs = np.concatenate([np.ones(a.shape[0]), np.zeros(reg.shape[0])])
    sol, _ = nnls(big, rhs, maxiter=50 * big.shape[1])
    return sol


def _gcv(a: np.ndarray, reg: np.ndarray, lam: float, sol: np.ndarray) -> float:
    r = a @ sol - 1.0
    free = sol > 0
    af, lf = a[:, free], reg[:, free]
    if af.shape[1]:
        mat = af.T @ af + lam * lam * (lf.T @ lf)
        trace = float(np.trace(af @ np.linalg.solve(mat, af.T)))
    else:
        trace = 0.0
    n = a.shape[0]
    return n * float(r @ r) / max(n - trace, 1e-12) ** 2


def relaxation_spectrum(omega: Any, gp: Any, gpp: Any, *, n_tau: int | None = None,
                        tau_range: tuple[float, float] | None = None,
                        lambdas: Any = None, fit_g_e: bool = True) -> Spectrum:
    """The Tikhonov-regularised spectrum H(τ) of G′, G″ [Pa] at ω [rad/s] (m,), λ by GCV.

    The grid spans ``tau_range`` [s] (default 0.01/ω_max … 100/ω_min) with ``n_tau`` points
    (default 20 a decade); ``lambdas`` the λ scanned (default 10⁻⁸ … 10¹, 46 values).
    Raises CalibrationError on bad data or options (naming them).
    """
    w, g1, g2 = _check_data(omega, gp, gpp)
    if w.size < 3:
        raise CalibrationError(f"{w.size} point(s): a spectrum needs at least 3")
    lo, hi = tau_range or (0.01 / w.max(), 100.0 / w.min())
    if not (0 < lo < hi and np.isfinite(hi)):
        raise CalibrationError(f"tau range {plain(lo)!r}-{plain(hi)!r} s: expected 0 < low < high")
    if n_tau is None:
        n_tau = int(np.ceil(20 * np.log10(hi / lo))) + 1
    if n_tau < 5:
        raise CalibrationError(f"n_tau {n_tau}: expected at least 5 relaxation times")
    tau = np.geomspace(lo, hi, n_tau)
    kp, kpp = _kernels(w, tau)
    data = np.concatenate([g1, g2])
    col_e = np.concatenate([np.full(w.size, float(fit_g_e)), np.zeros(w.size)])
    # unknowns h = [H_j, G_e] / scale (scale the data's geometric-mean modulus: λ scale-free)
    scale = float(np.exp(np.mean(np.log(data))))
    a = np.hstack([np.vstack([kp, kpp]), col_e[:, None]]) / data[:, None]
    a_s = a * scale
    reg_s = np.hstack([np.diff(np.eye(n_tau), 2, axis=0), np.zeros((n_tau - 2, 1))])
    lams = np.geomspace(1e-8, 1e1, 46) if lambdas is None else np.asarray(lambdas, float)
    if lams.size == 0 or not np.all(np.isfinite(lams) & (lams > 0)):
        raise CalibrationError(f"lambdas {lams.tolist()}: expected values > 0")
    sols = [_solve(a_s, reg_s, lam) for lam in lams]
    gcv = np.array([_gcv(a_s, reg_s, lam, s) for lam, s in zip(lams, sols)])
    best = int(np.argmin(gcv))
    sol = sols[best] * scale
    r = a @ sol - 1.0
    spec = Spectrum(tau, sol[:n_tau], float(sol[n_tau]), float(lams[best]), "gcv", lams, gcv,
                    float(np.sqrt(np.mean(r ** 2)) * 100), (float(w.min()), float(w.max())))
    spec.peaks = spectrum_peaks(tau, spec.H)
    return spec


def spectrum_peaks(tau: np.ndarray, H: np.ndarray, min_fraction: float = 0.05) -> list[float]:
    """τ [s] of the interior local maxima of H(τ) at least ``min_fraction`` of the largest
    interior value, refined by a parabola through log H at the three points around each (the
    grid's ends are no peaks: there H stands for what lies beyond the grid)."""
    lt = np.log(tau)
    out = []
    top = float(H[1:-1].max()) if H.size > 2 else 0.0
    for j in range(1, H.size - 1):
        if H[j] > H[j - 1] and H[j] >= H[j + 1] and H[j] >= min_fraction * top > 0:
            y = np.log(np.maximum(H[j - 1:j + 2], top * 1e-300))
            den = y[0] - 2 * y[1] + y[2]
            shift = 0.5 * (y[0] - y[2]) / den if den < 0 else 0.0
            h = (lt[j + 1] - lt[j - 1]) / 2
            out.append(float(np.exp(lt[j] + np.clip(shift, -0.5, 0.5) * h)))
    return out


def arm_count_criterion(omega: Any, gp: Any, gpp: Any, *, max_arms: int = 8,
                        criterion: str = "bic", resolution: float = DATA_RESOLUTION,
                        fit_k_e: bool = True, n_starts: int = 4, seed: int = 0
                        ) -> dict[str, Any]:
    """The number of Maxwell arms the data support by ``criterion`` ("bic" or "aic").

    Returns {"criterion", "recommended", "resolution", "table": [{"arms_tried", "arms" (left
    after dropping arms at k = 0), "rmsd_pct", "aic", "bic"}, ...], "fits": {N: FitResult}};
    N runs 1 … min(max_arms, the most the points allow)."""
    from tibpm.analysis.fit_arms import fit_maxwell

    if criterion not in INFORMATION_CRITERIA:
        raise CalibrationError(f"criterion {criterion!r}: expected one of "
                               f"{', '.join(INFORMATION_CRITERIA)}")
    w, g1, g2 = _check_data(omega, gp, gpp)
    n = 2 * w.size
    top = min(int(max_arms), (w.size - int(fit_k_e)) // 2)   # the fitter needs m >= p
    if top < 1:
        raise CalibrationError(f"{w.size} point(s): too few for one Maxwell arm and a criterion")
    table, fits = [], {}
    for arms in range(1, top + 1):
        fit = fit_maxwell(w, g1, g2, arms=arms, fit_k_e=fit_k_e, n_starts=n_starts, seed=seed)
        rss = max(fit.cost, n * resolution ** 2)
        p = 2 * fit.arms + int(fit_k_e)
        base = n * np.log(rss / n)
        table.append({"arms": fit.arms, "arms_tried": arms, "rmsd_pct": fit.rmsd_pct,
                      "aic": float(base + 2 * p), "bic": float(base + p * np.log(n))})
        fits[arms] = fit
    scores = np.array([row[criterion] for row in table])
    # the fewest arms left (a fit of N may drop arms at k = 0) among the minimal scores
    best = min(row["arms"] for row, sc in zip(table, scores) if sc <= scores.min() + 1e-9)
    return {"criterion": criterion, "recommended": int(best), "table": table, "fits": fits,
            "resolution": resolution}
