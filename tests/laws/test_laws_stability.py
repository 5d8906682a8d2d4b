"""Stable time step of a viscoelastic bond: the estimate of
:func:`tibpm.mechanics.stable_dt.critical_time_step` with the laws' ``stability_terms`` against the
exact stability limit of velocity Verlet on one bond between two particles, and the engine's
instability check on that system.

For two free particles and one bond the whole step (kick, drift, channel update, kick) is a
linear map of (relative extension, relative velocity, law history); its spectral radius
exceeds 1 exactly where the step is unstable. The laws' flip-mode stiffness makes the estimate
exact for this system (:func:`tibpm.laws.base.flip_stiffness`).
"""

import numpy as np
import pytest

from tibpm.analysis.viscoelastic import BURGERS_SETS, MATERIAL_1

from factories import two_bonded_particles

INTEGRATORS = ("exponential", "trapezoidal")
R = 0.5e-3         # m, particle radius
DENSITY = 1000.0   # kg/m³


def step_map(law, system, dt):
    """The linear map of one Verlet step on the relative coordinate u = x₁ − x₀ along the bond:
    state (u, v, history...), force g·s with g = A/L, relative acceleration −(2/m) g s."""
    c = np.asarray(law.coefficients(dt))
    g = np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    w = 2.0 / system.mass[0]
    if law.name == "burgers":
        phi = c[:4].reshape(2, 2)
        gain = c[4:6]
        out = np.array([1.0, 0.0])
    else:
        n = law.n_arms
        a, b, k_e = c[:n], c[n:2 * n], c[2 * n]
        phi = np.diag(np.concatenate([a, [1.0] if law.has_spring else []]))
        gain = np.concatenate([b, [k_e] if law.has_spring else []])
        out = np.ones(len(gain))
    nh = len(gain)

    def one(state):
        u, v, h = state[0], state[1], state[2:]
        v_half = v - 0.5 * dt * w * g * (out @ h)
        u_new = u + dt * v_half
        h_new = phi @ h + gain * (u_new - u)
        v_new = v_half - 0.5 * dt * w * g * (out @ h_new)
        return np.concatenate([[u_new, v_new], h_new])

    return np.column_stack([one(e) for e in np.eye(2 + nh)])


def spectral_radius(law, system, dt):
    return float(np.max(np.abs(np.linalg.eigvals(step_map(law, system, dt)))))


def true_limit(law, system, guess):
    """The smallest Δt whose step map has spectral radius > 1 (+1e-9), by bracketing upward
    from a stable Δt and bisection."""
    lo = guess * 0.25
    assert spectral_radius(law, system, lo) <= 1 + 1e-9
    hi = lo
    while spectral_radius(law, system, hi) <= 1 + 1e-9:
        lo, hi = hi, hi * 1.25
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if spectral_radius(law, system, mid) <= 1 + 1e-9:
            lo = mid
        else:
            hi = mid
    return hi


def law_cases():
    cases = [("maxwell", MATERIAL_1),
             ("maxwell", {"k": [1e4, 1e6], "mu": [1e2, 1.0], "k_e": 0.0}),
             ("maxwell", {"k": [1e6, 1e6, 1e6], "mu": [1.0, 10.0, 100.0], "k_e": 1e3}),
             ("elastic", {"k": 1e6})]
    cases += [("burgers", s["params"]) for s in BURGERS_SETS[::2]]
    cases.append(("burgers", {"k_m": 4e6, "mu_m": 60.0, "k_k": 1e5, "mu_k": 5.0}))
    return cases


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_estimate_is_the_exact_two_particle_limit(integrator):
    """critical_time_step on two particles equals the Δt where the step map's spectral radius
    passes 1, to 2e-8 (measured 4.0e-9: the bisections' stopping rules), for maxwell, elastic
    and burgers bonds whose fastest τ lies below, at and above the limit (with the exponential
    update an arm with τ ≪ Δt counts as 2μ/Δt, and one with τ ~ Δt in between: the old
    spring/dashpot split was 2× too small for material 1)."""
    from tibpm.laws import make_law
    from tibpm.mechanics.stable_dt import critical_time_step

    system = two_bonded_particles(R, DENSITY)
    for name, params in law_cases():
        law = make_law(name, params, integrator)
        est = critical_time_step(system, law, tangential=False)
        exact = true_limit(law, system, est)
        assert abs(est / exact - 1) < 2e-8, (name, params, est, exact)   # measured 4.0e-9


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_two_particles_stable_below_and_caught_above_the_estimate(taichi, integrator):
    """Material 1's maxwell bond between two 0.5 mm spheres (1000 kg/m³), stretched 1 % at the
    start: bounded (the extension never exceeds the initial stretch) for 10⁵ steps at 0.9× the
    estimate, before any safety factor; InstabilityError from Simulation.run at 2× (and at
    1.05×: the estimate is tight)."""
    from tibpm.laws import make_law
    from tibpm.engine import InstabilityError, Simulation
    from tibpm.mechanics.stable_dt import critical_time_step

    system = two_bonded_particles(R, DENSITY)
    law = make_law("maxwell", MATERIAL_1, integrator)
    dt_c = critical_time_step(system, law, tangential=False)
    sim = Simulation(system, law, 0.9 * dt_c, tangential=False)
    stretch = 0.01 * system.rest_length[0]

    def start(factor):
        sim.set_dt(factor * dt_c)
        sim.reset()
        x = system.position.copy()
        x[1, 0] += stretch
        sim.x.from_numpy(x)

    ext = []

    def sample(s):
        x = s.x.to_numpy()
        ext.append(np.linalg.norm(x[1] - x[0]) - system.rest_length[0])

    start(0.9)
    sim.run(100_000, every=200, on_sample=sample, check_every=50, dt_estimate=dt_c)
    ext = np.asarray(ext)
    assert sim.step_count == 100_000
    # bound: stability (no growth past the initial stretch), not an accuracy
    assert np.all(np.isfinite(ext)) and np.max(np.abs(ext)) <= stretch
    d = sim.diagnostics()
    assert d["non_finite"] == 0 and np.isfinite(d["kinetic_energy"])

    for factor in (2.0, 1.05):
        start(factor)
        with pytest.raises(InstabilityError) as err:
            sim.run(100_000, every=200, check_every=50, dt_estimate=dt_c)
        assert err.value.step < 20_000   # bound: how soon the instability is caught, not an accuracy
        assert err.value.dt == pytest.approx(factor * dt_c)
