"""Moduli from an oscillatory stress record (numpy only).

The stress response of a linear viscoelastic sample to γ(t) = γ₀ sin ωt started from rest is
σ(t) = γ₀ (G′ sin ωt + G″ cos ωt) + Σ_i c_i e^{−t/τ_i}: the steady response plus one decaying
exponential per relaxation time of the law (for a bonded network too, by the correspondence
principle). A linear least-squares fit with those basis functions over whole periods gives G′
and G″ without waiting for the slow arms to relax; relaxation times far longer than the fitted
window are represented by an offset and a drift instead, far shorter ones are left out.
"""

from __future__ import annotations

import numpy as np


def transient_columns(t, omega: float, relaxation_times=()) -> list:
    """The start-up basis functions of a fit over the samples t (n,) s: e^{−(t−t₀)/τ} for each
    relaxation time τ (s) between 0.02 periods and 20 × the window, and an offset and a linear
    drift if any τ is longer (shorter ones have died out)."""
    span = t[-1] - t[0]
    period = 2 * np.pi / omega
    cols, slow = [], False
    for tau in relaxation_times:
        if tau > 20.0 * span:
            slow = True
        elif tau > 0.02 * period:
            cols.append(np.exp(-(t - t[0]) / tau))
    if slow:
        cols += [np.ones_like(t), (t - t[0]) / span]
    return cols


def fit_moduli(t, stress, omega: float, strain_amplitude: float, relaxation_times=(),
               window: tuple[float, float] | None = None):
    """(G′, G″, rms residual / amplitude) in Pa from samples of σ(t).

    t: (n,) s; stress: (n,) Pa; omega: rad/s; strain_amplitude: γ₀ (1);
    relaxation_times: the law's τ_i (s); window: (t_start, t_end) of the fit, whole periods.
    """
    t = np.asarray(t, float)
    s = np.asarray(stress, float)
    if window is not None:
        sel = (t >= window[0] - 1e-12 * window[1]) & (t <= window[1] * (1 + 1e-12))
        t, s = t[sel], s[sel]
    cols = [np.sin(omega * t), np.cos(omega * t)] + transient_columns(t, omega,
                                                                      relaxation_times)
    basis = np.stack(cols, axis=1)
    scale = np.linalg.norm(basis, axis=0)
    coef, *_ = np.linalg.lstsq(basis / scale, s, rcond=None)
    coef = coef / scale
    resid = s - basis @ coef
    amp = np.hypot(coef[0], coef[1])
    return (coef[0] / strain_amplitude, coef[1] / strain_amplitude,
            float(np.sqrt(np.mean(resid ** 2)) / max(amp, 1e-300)))
