"""A cantilever of bonded spheres, bending and twisting moments on, against the closed form of
the discrete chain (:mod:`tibpm.mechanics.chain_beam`: the joint sums and their tip
polynomials) and against Euler–Bernoulli.

N + 1 equal spheres on the x axis, touching (bond length L = 2r), area-matched bonds
(R_b = L/√π); sphere 0 clamped (a prescribed group: no motion, no spin), a force F ŷ on
sphere N. Euler–Bernoulli with EI = k I is approached as (3/(4πα) − 1/4)/N² (0.347/N² at
α = 0.4: 1.4 % at N = 5, 0.087 % at N = 20, 0.022 % at N = 40)."""

import math

import numpy as np
import pytest

from tibpm.engine.terms.base import ForceTerm
from tibpm.laws import make_law
from tibpm.mechanics import chain_beam

R = 0.5e-3         # m
K = 1.0e6          # Pa
ALPHA = 0.4
DENSITY = 1000.0   # kg/m³


def chain(n):
    """N + 1 touching spheres along x (bonds 0–1, …, (N−1)–N), sphere 0 in group 1."""
    system = chain_beam.chain_system(n, R, DENSITY)
    assert system.n_bonds == n
    return system


def network_solve(system, force):
    """(u_y (N+1,) m, θ_z (N+1,) rad) of the linear network, sphere 0 held, F ŷ on sphere N
    (:func:`tibpm.mechanics.chain_beam.network_cantilever`)."""
    return chain_beam.network_cantilever(system, K, ALPHA, force)


@pytest.mark.parametrize("n", [4, 12, 40])
def test_network_cantilever_is_the_discrete_closed_form(n):
    """The linear network's static solve against the joint sums, every sphere, and the tip
    polynomials: a direct sparse solve, so round-off only, growing with the chain's condition
    number ~N⁴: measured 6.4e-15, 3.0e-13, 9.2e-11 at N = 4, 12, 40; bound 2.5e-16 N⁴
    (6.4e-14, 5.2e-12, 6.4e-10)."""
    bound = 2.5e-16 * n ** 4    # bound: round-off of the solve (κ ~ N⁴), 7-18 × measured
    system = chain(n)
    geom = (system.rest_length[0], system.bond_radius[0], K, ALPHA)
    force = 1.0e-6
    u, theta = network_solve(system, force)
    u_cf, th_cf = chain_beam.deflection(n, force, *geom)
    u_tip, th_tip = chain_beam.tip(n, force, *geom)
    assert abs(u_cf[-1] / u_tip - 1) <= 1e-13     # the sums are the polynomials
    assert abs(th_cf[-1] / th_tip - 1) <= 1e-13
    assert np.abs(u - u_cf).max() / u_tip <= bound, (u, u_cf)
    assert np.abs(theta - th_cf).max() / th_tip <= bound, (theta, th_cf)


def test_chain_converges_to_euler_bernoulli_as_one_over_n_squared():
    """u_N / (F (NL)³/(3kI)) − 1 of the network solve times N² is the chain's constant
    3I/(αAL²) − 1/4 = 3/(4πα) − 1/4 at N = 5, 10, 20: measured to 7.9e-11 of it (the excess
    is 9e-4 of u_N at N = 20, so the solve's round-off counts N²/c ≈ 1e3 ×); bound 1e-9."""
    want = 3 / (4 * math.pi * ALPHA) - 0.25
    force = 1.0e-6
    for n in (5, 10, 20):
        system = chain(n)
        length, rb = system.rest_length[0], system.bond_radius[0]
        assert abs(chain_beam.excess_constant(length, rb, ALPHA) / want - 1) <= 1e-14
        u, _ = network_solve(system, force)
        euler_bernoulli = chain_beam.euler_bernoulli_tip(n, force, length, rb, K)
        excess = (u[-1] / euler_bernoulli - 1) * n ** 2
        assert abs(excess / want - 1) <= 1e-9, (n, excess, want)  # bound: round-off × N²/c


class TipLoad(ForceTerm):
    """A constant force ``force`` (3,) N on the free particle ``particle``."""

    name = "tip load"

    def __init__(self, particle, force):
        self.particle, self.force = int(particle), [float(c) for c in force]

    def allocate(self, sim):
        import taichi as ti

        self.load = ti.Vector.field(3, ti.f64, ())
        self.load[None] = self.force

    def particle_force(self, sim):
        import taichi as ti

        load, tip = self.load, self.particle

        @ti.func
        def tip_force(p):
            f = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
            if p == tip:
                f = load[None]
            return f, ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)

        return tip_force


def settle(sim, x0, chunk=1000, max_chunks=100, rel=1e-11):
    """Step until the tip's deflection changes by less than ``rel`` of itself over a chunk;
    returns the displacements (N+1, 3) m and the steps taken."""
    last = None
    for k in range(1, max_chunks + 1):
        sim.step(chunk)
        u = sim.state()["position"] - x0
        if last is not None and abs(u[-1, 1] - last) <= rel * abs(u[-1, 1]):
            return u, k * chunk
        last = u[-1, 1]
    raise AssertionError(f"not settled in {max_chunks * chunk} steps: tip {u[-1]}")


def test_engine_cantilever_settles_to_the_closed_form(taichi):
    """The Taichi engine, six bonds, the tip load applied from rest with local damping
    (α_d = 0.7) until the tip stops: every sphere's deflection against the joint sums.
    The load keeps the tip rotation at θ_N = 1e-6 rad: the error is the bond model's geometric
    non-linearity, ∝ θ_N² (4.5e-11 at θ_N = 1e-5), over a round-off floor of 2e-13 (θ_N =
    1e-7). Settled in 9000 steps; measured 7.7e-13 of u_N, bound 5e-12. The bending moment
    halved in the engine gives an error of 0.98 (the bending share of u_N doubled)."""
    from tibpm.engine import Motion, Simulation
    from tibpm.engine.terms.damping import LocalDamping
    from tibpm.mechanics.stable_dt import critical_time_step

    n = 6
    system = chain(n)
    geom = (system.rest_length[0], system.bond_radius[0], K, ALPHA)
    force = 1e-6 / chain_beam.tip(n, 1.0, *geom)[1]          # θ_N = 1e-6 rad
    law = make_law("elastic", {"k": K})
    dt = 0.5 * critical_time_step(system, law, alpha=ALPHA, tangential=True, moments=True,
                                  prescribed_groups=(1,))
    sim = Simulation(system, law, dt, alpha=ALPHA, tangential=True, moments=True,
                     motions={1: Motion()},
                     terms=[TipLoad(n, (0.0, force, 0.0)), LocalDamping(0.7)])
    u, steps = settle(sim, system.position.copy())
    u_cf, _ = chain_beam.deflection(n, force, *geom)
    err = np.abs(u[:, 1] - u_cf).max() / u_cf[-1]
    assert err <= 5e-12, (err, steps, u[:, 1], u_cf)
    # no out-of-plane motion; along x only the shortening by the rotation, ~θ² ℓ (4e-7 u_N)
    assert np.abs(u[:, [0, 2]]).max() <= 1e-6 * u_cf[-1]
