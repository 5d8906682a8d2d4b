"""Higher harmonics of an oscillatory stress record (large-amplitude oscillatory shear), numpy only.

Driven by γ(t) = γ₀ sin ωt, a nonlinear sample answers with a periodic stress whose Fourier
series has (for a response odd in γ) only odd harmonics: σ(t) = Σ_n I_n sin(nωt + φ_n). The
relative intensities I₃/I₁ and I₅/I₁ measure the nonlinearity (FT-rheology; Hyun et al.,
Prog. Polym. Sci. 36 (2011) 1697). An even harmonic (I₂, a normal-stress-like asymmetry) is
fitted too, so that it does not leak into the odd ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["harmonic_intensities"]


def harmonic_intensities(t, stress, omega: float, window: tuple[float, float],
                         highest: int = 7, relaxation_times=()) -> np.ndarray:
    """Intensities I_n (Pa), n = 0 … ``highest``, of σ(t) over ``window`` (s, whole periods): a
    least-squares fit of an offset, a linear drift, sin/cos of nωt, n = 1 … highest, and the
    start-up transients of the law's ``relaxation_times`` (s; as in
    tibpm.analysis.oscillation.fit_moduli, so that a decaying arm does not leak into the
    harmonics). I_0 is the offset. t: (n,) s; stress: (n,) Pa; omega: rad/s. Needs at least
    2·highest + 3 samples in the window."""
    from tibpm.analysis.oscillation import transient_columns

    t = np.asarray(t, float)
    s = np.asarray(stress, float)
    sel = (t >= window[0] - 1e-12 * abs(window[1])) & (t <= window[1] * (1 + 1e-12))
    t, s = t[sel], s[sel]
    if len(t) < 2 * highest + 3:
        raise ValueError(f"{len(t)} samples in the window: need at least {2 * highest + 3} "
                         f"for harmonics up to {highest}")
    span = max(t[-1] - t[0], 1e-300)
    cols = [np.ones_like(t), (t - t[0]) / span]
    for n in range(1, highest + 1):
        cols += [np.sin(n * omega * t), np.cos(n * omega * t)]
    cols += transient_columns(t, omega, relaxation_times)
    coef, *_ = np.linalg.lstsq(np.stack(cols, axis=1), s, rcond=None)
    out = np.empty(highest + 1)
    out[0] = abs(coef[0])
    out[1:] = np.hypot(coef[2:2 + 2 * highest:2], coef[3:3 + 2 * highest:2])
    return out
