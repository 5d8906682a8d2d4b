"""Odd-harmonic intensities of a stress record (tibpm.analysis.harmonics), no Taichi: a synthetic
signal with known harmonics, an offset and a drift gives them back to 1e-12."""

import numpy as np
import pytest

from tibpm.analysis.harmonics import harmonic_intensities


def test_known_harmonics_with_offset_and_drift():
    w = 3.0
    t = np.linspace(0, 4 * 2 * np.pi / w, 801)
    s = (2.0 * np.sin(w * t + 0.4) + 0.2 * np.sin(3 * w * t + 0.3) + 0.04 * np.cos(5 * w * t)
         + 0.05 * np.sin(2 * w * t) + 0.7 + 0.01 * t)
    i = harmonic_intensities(t, s, w, (t[0], t[-1]))
    assert i[1] == pytest.approx(2.0, rel=1e-12)
    assert i[3] / i[1] == pytest.approx(0.1, rel=1e-10)
    assert i[5] / i[1] == pytest.approx(0.02, rel=1e-10)
    assert i[2] == pytest.approx(0.05, rel=1e-10)
    assert i[7] < 1e-12    # bound: round-off of an absent harmonic (measured 3.9e-16 of i₁ = 2)


def test_too_few_samples():
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match="10 samples"):
        harmonic_intensities(t, np.sin(t), 2 * np.pi, (0, 1))


def test_a_decaying_arm_does_not_leak_into_the_harmonics():
    w, tau = 3.0, 0.4
    t = np.linspace(0, 3 * 2 * np.pi / w, 601)
    s = np.sin(w * t) + 0.01 * np.sin(3 * w * t) + 0.5 * np.exp(-t / tau)
    with_tau = harmonic_intensities(t, s, w, (t[0], t[-1]), relaxation_times=[tau])
    without = harmonic_intensities(t, s, w, (t[0], t[-1]))
    assert with_tau[3] == pytest.approx(0.01, rel=1e-9)
    assert abs(without[3] - 0.01) > 1e-4    # bound: must differ (the relaxation leaks in)
