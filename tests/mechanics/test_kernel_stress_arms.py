"""The kernel-stress material's arm update (tibpm.mechanics.kernel_formulas.arm_update) under a
small oscillatory simple shear reproduces the law's G*(ω): material 1's four arms and k_e at
0.6–632 rad/s, 400 steps a period (coarser than any scene's Δt), G′ and G″ fitted over two
periods after two. Together with the velocity gradient, exact in a linear velocity field
(tests/engine/test_kernel_stress.py), this is the material's G*(ω) at small strain without a
calibration factor."""

import numpy as np
import pytest

from tibpm.laws import make_law
from tibpm.mechanics.kernel_formulas import arm_update

K = np.array([3067.0, 13890.0, 3980000.0, 4065.6])
MU = np.array([3711.0, 108.7, 63.1, 373.4])
K_E = 7422.8


def fitted_modulus(omega: float, steps_per_period: int = 400, strain: float = 1e-4) -> complex:
    g = np.append(K, K_E)
    lam = np.append(MU / K, 0.0)      # 0: the elastic arm
    period = 2 * np.pi / omega
    dt = period / steps_per_period
    tau = np.zeros((len(g), 3, 3))
    t, stress = [], []
    for s in range(4 * steps_per_period):
        grad = np.zeros((3, 3))
        grad[0, 1] = strain * omega * np.cos(omega * (s + 0.5) * dt)
        tau = np.array([arm_update(tau[a], grad, g[a], lam[a], dt) for a in range(len(g))])
        t.append((s + 1) * dt)
        stress.append(tau[:, 0, 1].sum())
    t, stress = np.asarray(t), np.asarray(stress)
    late = t > 2 * period
    basis = np.stack([strain * np.sin(omega * t[late]), strain * np.cos(omega * t[late])], 1)
    gp, gpp = np.linalg.lstsq(basis, stress[late], rcond=None)[0]
    return complex(gp, gpp)


@pytest.mark.parametrize("omega", [0.6, 4.4, 32.0, 234.0, 632.0])
def test_oscillatory_shear_gives_the_laws_complex_modulus(omega):
    """G′ and G″ within 0.5 % of the law's (measured: at most 0.22 %, G′ at 234 rad/s)."""
    law = make_law("maxwell", {"k": K.tolist(), "mu": MU.tolist(), "k_e": K_E})
    exact = complex(law.complex_modulus(omega))
    fitted = fitted_modulus(omega)
    assert fitted.real == pytest.approx(exact.real, rel=5e-3)
    assert fitted.imag == pytest.approx(exact.imag, rel=5e-3)
