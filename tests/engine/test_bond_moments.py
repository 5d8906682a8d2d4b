"""A bond's bending and twisting moments against the bond model's closed forms.

Two touching spheres on the x axis, one elastic bond (stiffness k, rest length L, radius R_b),
turned kinematically against each other by opposite spins ±ω/2 for n steps of Δt (positions
held): the relative rotation is θ = ω n Δt and, with equal radii, the surface points at the
lever arms do not move apart, so the shear channel stays at zero. The bond model
(tibpm.engine.kinematics) gives
- pure bending (spins normal to the axis): M = k (I/L) θ, I = π R_b⁴/4;
- pure twist (spins along the axis): M = α k (J/L) θ n, J = 2I;
on particle i, minus on j. The increments sum exactly for an elastic law at fixed positions:
measured error ≤ 2.3e-16 (round-off), bound 1e-13. Planted faults caught: the bending moment
halved in kinematics.py (error 0.5, not caught by the files that compare paths or turn
frames), the twist's α dropped (error 0.6 at α = 0.4), J = I instead of 2I (error 0.5)."""

import math

import numpy as np
import pytest

from tibpm.laws import make_law

from factories import two_bonded_particles

R = 0.5e-3
K = 1.0e6          # Pa
ALPHA = 0.4
DT = 1.0e-6        # s
STEPS = 200
OMEGA = 5.0        # rad/s: θ = 1e-3 rad in 200 steps
BOUND = 1e-13      # round-off only (measured ≤ 2.3e-16); room for a changed summation order


def _turned_pair(spin_axis, law_name="elastic", params=None):
    """Torques (2, 3) N·m on the pair after ±ω/2 spins about ``spin_axis`` for STEPS steps,
    the bond readout (force, torque_i, torque_j) and the system."""
    from tibpm.engine import Simulation

    system = two_bonded_particles(R, 1000.0)
    law = make_law(law_name, params or {"k": K})
    sim = Simulation(system, law, DT, alpha=ALPHA, tangential=True, moments=True)
    spins = np.outer([-0.5, 0.5], np.asarray(spin_axis, float) * OMEGA)
    sim.v.from_numpy(np.zeros((2, 3)))
    for _ in range(STEPS):
        sim.w.from_numpy(spins)
        sim.compute_forces()
    return sim.state()["torque"], sim.bond_forces(), system


def _stiffness(system):
    """(k I/L, α k J/L) N·m/rad of the pair's bond."""
    rb, length = system.bond_radius[0], system.rest_length[0]
    inertia = math.pi * rb ** 4 / 4
    return K * inertia / length, ALPHA * K * 2 * inertia / length


@pytest.mark.parametrize("axis", [[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
def test_pure_bending_moment_is_stiffness_times_rotation(taichi, axis):
    torque, bond, system = _turned_pair(axis)
    k_bend, _ = _stiffness(system)
    theta = OMEGA * STEPS * DT
    want = k_bend * theta * np.asarray(axis)
    scale = np.linalg.norm(want)
    for got in (torque[0], bond["torque_i"][0]):
        assert np.abs(got - want).max() / scale <= BOUND, (got, want)
    for got in (torque[1], bond["torque_j"][0]):
        assert np.abs(got + want).max() / scale <= BOUND, (got, want)
    assert np.abs(bond["force"][0]).max() <= BOUND * scale / R   # no shear, no stretch


def test_pure_twisting_moment_is_stiffness_times_rotation(taichi):
    torque, bond, system = _turned_pair([1.0, 0.0, 0.0])
    _, k_twist = _stiffness(system)
    theta = OMEGA * STEPS * DT
    want = np.array([k_twist * theta, 0.0, 0.0])
    scale = np.linalg.norm(want)
    assert np.abs(torque[0] - want).max() / scale <= BOUND, (torque[0], want)
    assert np.abs(torque[1] + want).max() / scale <= BOUND, (torque[1], want)
    assert np.abs(bond["torque_i"][0] - want).max() / scale <= BOUND


def test_maxwell_bending_relaxes_as_the_law(taichi):
    """A one-arm Maxwell law (k_e, k₁, τ = μ/k₁) turned at a constant relative rate ω: the
    bending stress is the law's ramp response k_e θ + k₁ τ ω (1 − e^{−t/τ}); the exponential
    update is exact at a constant rate: measured 5.6e-16, bound 1e-13 (round-off only)."""
    k_e, k1, mu = 2.0e5, 1.0e6, 100.0       # Pa, Pa, Pa·s: τ = 1e-4 s, half the run
    tau = mu / k1
    params = {"k_e": k_e, "k": [k1], "mu": [mu]}
    torque, _, system = _turned_pair([0.0, 0.0, 1.0], "maxwell", params)
    rb, length = system.bond_radius[0], system.rest_length[0]
    geom = math.pi * rb ** 4 / 4 / length
    t = STEPS * DT
    stress = k_e * OMEGA * t + k1 * tau * OMEGA * (1 - math.exp(-t / tau))
    want = geom * stress
    assert abs(torque[0][2] / want - 1) <= BOUND, (torque[0][2], want)
