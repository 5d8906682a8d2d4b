"""Bond laws: one bond through the scenes' Taichi channel update against exact,
independently computed responses; the extreme and stiff limits; Burgers = two Maxwell arms.

Every Taichi response comes from :func:`tibpm.laws.bond_response`, which runs the very
``update`` ``@ti.func`` the step kernel calls. The oracles never touch the laws' coefficient
code: the exact response of a generalized Maxwell body to the piecewise-linear strain history
that the time steps define is computed by superposition with the integral of the relaxation
modulus, I(t) = ∫₀ᵗ G = k_e t + Σ μ_i (1 − e^{−t/τ_i}):

    σ(t_n) = Σ_{j<n} r_j [I(t_n − t_j) − I(t_n − t_{j+1})],   r_j = (ε_{j+1} − ε_j)/Δt,

a direct O(n²) convolution; a Burgers body enters through its exact two-arm Maxwell equivalent
(:func:`tibpm.analysis.viscoelastic.burgers_to_maxwell`), itself checked here against scipy's
ODE solution of the series model. "Relative error" is max |σ − σ_exact| / max |σ_exact|.
"""

import math

import numpy as np
import pytest

from tibpm.analysis.viscoelastic import (MATERIAL_1, burgers_to_maxwell, creep_compliance,
                                         moduli)

INTEGRATORS = ("exponential", "trapezoidal")


# ----------------------------------------------------------------------------- oracles

def _maxwell_arms(law, params):
    """(k, μ, k_e) arrays of the generalized Maxwell body equal to ``law``/``params``."""
    if law == "burgers":
        params = burgers_to_maxwell(params)
    if law == "elastic":
        return np.zeros(0), np.zeros(0), float(params["k"])
    return (np.asarray(params["k"], float), np.asarray(params["mu"], float),
            float(params["k_e"]))


def exact_piecewise_linear(law, params, strain, dt):
    """Exact stress of the law under the piecewise-linear interpolant of ``strain`` (one value
    per step of ``dt``), by superposition of ramp responses (independent of the laws' code)."""
    strain = np.asarray(strain, float)
    n = strain.size
    k, mu, k_e = _maxwell_arms(law, params)
    rate = np.diff(strain) / dt
    out = np.zeros(n)
    out[1:] += k_e * (strain[1:] - strain[0])
    m = np.arange(n - 1) * dt                     # t_n − t_{j+1} for n − 1 − j = 0, 1, ...
    for ki, mi in zip(k, mu):
        if math.isinf(mi):
            out[1:] += ki * (strain[1:] - strain[0])
            continue
        tau = mi / ki

        def integral(t):  # ∫₀ᵗ k e^{−s/τ} ds
            return -mi * np.expm1(-t / tau)

        kernel = integral(m + dt) - integral(m)   # response at t_n to a unit rate on step j
        out[1:] += np.convolve(rate, kernel)[: n - 1]
    return out


def exact_smooth_sine(law, params, eps0, omega, t):
    """Exact stress under the smooth ε = ε₀ sin ωt from rest: per arm
    s = k ε₀ ωτ/(1 + (ωτ)²) (ωτ sin ωt + cos ωt − e^{−t/τ})."""
    k, mu, k_e = _maxwell_arms(law, params)
    out = k_e * eps0 * np.sin(omega * t)
    for ki, mi in zip(k, mu):
        x = omega * mi / ki
        out = out + ki * eps0 * x / (1 + x * x) * (x * np.sin(omega * t) + np.cos(omega * t)
                                                   - np.exp(-t * ki / mi))
    return out


def rel_err(s, ref):
    return float(np.max(np.abs(s - ref)) / np.max(np.abs(ref)))


def tau_min(law, params):
    k, mu, _ = _maxwell_arms(law, params)
    return float(np.min(mu / k))


# ----------------------------------------------------------------------------- parameter sets

def random_sets(seed=3):
    """Random maxwell (1–4 arms, with and without k_e) and burgers sets, k and μ each drawn
    log-uniformly over 6 decades (k in 1e2…1e8 Pa, μ in 1e-1…1e5 Pa·s)."""
    rng = np.random.default_rng(seed)
    sets = []
    for n_arms, with_spring in [(1, False), (2, True), (3, False), (4, True), (4, False)]:
        k = 10 ** rng.uniform(2, 8, n_arms)
        mu = 10 ** rng.uniform(-1, 5, n_arms)
        k_e = float(10 ** rng.uniform(2, 8)) if with_spring else 0.0
        sets.append(("maxwell", {"k": k.tolist(), "mu": mu.tolist(), "k_e": k_e}))
    for _ in range(4):
        k_m, k_k = 10 ** rng.uniform(2, 8, 2)
        mu_m, mu_k = 10 ** rng.uniform(-1, 5, 2)
        sets.append(("burgers", {"k_m": k_m, "mu_m": mu_m, "k_k": k_k, "mu_k": mu_k}))
    return sets


RANDOM_SETS = random_sets()


def test_random_sets_span_six_decades():
    ks = np.concatenate([_maxwell_arms(*s)[0] for s in RANDOM_SETS if s[0] == "maxwell"]
                        + [[s[1]["k_m"], s[1]["k_k"]] for s in RANDOM_SETS if s[0] == "burgers"])
    mus = np.concatenate([_maxwell_arms(*s)[1] for s in RANDOM_SETS if s[0] == "maxwell"]
                         + [[s[1]["mu_m"], s[1]["mu_k"]] for s in RANDOM_SETS
                            if s[0] == "burgers"])
    assert np.log10(ks.max() / ks.min()) > 4.5
    assert np.log10(mus.max() / mus.min()) > 4.5


def histories(n, eps0=1e-3):
    """The three strain histories (a step, a ramp and hold, a sinusoid from rest), one value per step (n values)."""
    i = np.arange(n)
    step = np.where(i >= 1, eps0, 0.0)                       # a step over the first Δt, held
    n_ramp = n // 3
    ramp = eps0 * np.minimum(i, n_ramp) / n_ramp             # constant rate, then hold
    sine = eps0 * np.sin(2 * np.pi * i / 400.0)              # a sinusoid from rest, 400 steps/period
    return {"step": step, "ramp_hold": ramp, "sine": sine}


# ----------------------------------------------------------------------------- the oracle itself

def test_oracle_matches_ode_solution_of_the_burgers_series_model():
    """The superposition oracle (via burgers_to_maxwell) against scipy's ODE solution of the
    series model ṡ = k_m (ε̇ − s/μ_m − u̇_k), μ_k u̇_k = s − k_k u_k under the same piecewise-
    linear strain."""
    from scipy.integrate import solve_ivp

    p = {"k_m": 2.0e4, "mu_m": 3.0e2, "k_k": 5.0e3, "mu_k": 40.0}
    dt, n = 1e-3, 300
    strain = 1e-3 * np.sin(2 * np.pi * np.arange(n) / 100.0)
    rate = np.diff(strain) / dt

    def rhs(t, x):
        j = min(int(t / dt), n - 2)
        s, u = x
        du = (s - p["k_k"] * u) / p["mu_k"]
        return [p["k_m"] * (rate[j] - s / p["mu_m"] - du), du]

    x = np.zeros(2)
    ode = [0.0]
    for j in range(n - 1):  # one solve per step: the rate jumps at the step boundaries
        sol = solve_ivp(rhs, (j * dt, (j + 1) * dt), x, method="LSODA", rtol=1e-12,
                        atol=1e-16, first_step=dt / 50)
        x = sol.y[:, -1]
        ode.append(x[0])
    assert rel_err(exact_piecewise_linear("burgers", p, strain, dt), np.array(ode)) < 1e-8


# ----------------------------------------------------------------------------- exact histories

@pytest.mark.parametrize("integrator,tol", [("exponential", 1e-6), ("trapezoidal", 1e-4)])
def test_one_bond_matches_exact_piecewise_linear_response(taichi, integrator, tol):
    """A step, a ramp-and-hold and a sinusoid from rest, at Δt = τ_min/100, for random sets:
    relative error < 1e-6 (L-stable, exact for piecewise-linear strain) and < 1e-4
    (trapezoidal, second order)."""
    from tibpm.laws import bond_response

    worst = {}
    for law, params in RANDOM_SETS:
        dt = tau_min(law, params) / 100.0
        for name, strain in histories(1200).items():
            s = bond_response(law, params, strain, dt, integrator)
            err = rel_err(s, exact_piecewise_linear(law, params, strain, dt))
            worst[(law, name)] = max(worst.get((law, name), 0.0), err)
    bad = {k: v for k, v in worst.items() if not v < tol}
    assert not bad, f"{integrator}: relative errors above {tol}: {bad}"
    if integrator == "exponential":
        assert max(worst.values()) < 1e-9  # bound: round-off (measured 2.7e-14), relative


def test_trapezoidal_error_is_second_order_not_rounding(taichi):
    """Guards the test above: the trapezoidal error is visible (> 1e-7 at τ_min/100), so
    the 1e-4 bound is not met by accident of an exact update."""
    from tibpm.laws import bond_response

    law, params = "maxwell", {"k": [1e4], "mu": [1.0], "k_e": 0.0}
    dt = 1e-6
    strain = histories(1200)["step"]
    s = bond_response(law, params, strain, dt, "trapezoidal")
    assert rel_err(s, exact_piecewise_linear(law, params, strain, dt)) > 1e-7


# ----------------------------------------------------------------------------- convergence

@pytest.mark.parametrize("law,params,omega", [
    ("maxwell", MATERIAL_1, 632.0),
    ("burgers", {"k_m": 5.03e5, "mu_m": 3.75e2, "k_k": 3.98e4, "mu_k": 77.86}, 632.0),
])
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_order_of_convergence_on_the_smooth_sinusoid(taichi, law, params, omega, integrator):
    """Error against the exact response to the smooth ε₀ sin ωt from rest (over 1.5 periods),
    for Δt = τ_min/4 … τ_min/64: the measured order is 2 ± 0.02 for both updates (the
    exponential one is exact only for the piecewise-linear interpolant, which is second-order
    accurate): fitted order off 2 by ≤ 2.2e-3, the local orders between successive Δt by
    ≤ 7.4e-3 (bound 0.03)."""
    from tibpm.laws import bond_response

    eps0 = 1e-3
    t_end = 1.5 * 2 * np.pi / omega
    dts, errs = [], []
    for div in (4, 8, 16, 32, 64):
        dt = tau_min(law, params) / div
        n = int(round(t_end / dt)) + 1
        t = np.arange(n) * dt
        s = bond_response(law, params, eps0 * np.sin(omega * t), dt, integrator)
        errs.append(rel_err(s, exact_smooth_sine(law, params, eps0, omega, t)))
        dts.append(dt)
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert abs(order - 2.0) < 0.02, (order, errs)     # measured ≤ 2.2e-3
    local = np.diff(np.log(errs)) / np.diff(np.log(dts))
    assert np.all(np.abs(local - 2.0) < 0.03), local       # measured ≤ 7.4e-3


# ----------------------------------------------------------------------------- burgers = maxwell

def test_burgers_equals_two_maxwell_arms(taichi):
    """Burgers and the two-arm Maxwell body of physics.md's mapping give the same stress to
    1e-9 under the L-stable update, on random sets, at steps from τ_min/100 to 100 τ_max."""
    from tibpm.laws import bond_response

    worst = 0.0
    for law, params in RANDOM_SETS:
        if law != "burgers":
            continue
        arms = burgers_to_maxwell(params)
        taus = np.asarray(arms["mu"]) / np.asarray(arms["k"])
        for dt in (taus.min() / 100, np.sqrt(taus.min() * taus.max()), taus.max() * 100):
            for strain in histories(900).values():
                sb = bond_response("burgers", params, strain, dt, "exponential")
                sm = bond_response("maxwell", arms, strain, dt, "exponential")
                worst = max(worst, rel_err(sb, sm))
    assert worst < 1e-9, worst    # bound: round-off (measured 7e-15), relative


def test_burgers_trapezoidal_equals_two_trapezoidal_maxwell_arms(taichi):
    """Crank–Nicolson commutes with the change of state variables, so the seed's Burgers update
    equals the trapezoidal update of the two equivalent arms (same ringing, same errors)."""
    from tibpm.laws import bond_response

    for law, params in RANDOM_SETS[-2:]:
        arms = burgers_to_maxwell(params)
        dt = tau_min(law, params) * 3.0
        strain = histories(600)["sine"]
        sb = bond_response("burgers", params, strain, dt, "trapezoidal")
        sm = bond_response("maxwell", arms, strain, dt, "trapezoidal")
        assert rel_err(sb, sm) < 1e-9


# ----------------------------------------------------------------------------- creep

def test_burgers_creep_follows_compliance(taichi):
    """A constant stress σ₀ on one Burgers bond creeps as ε = σ₀ J(t) within 1e-3.

    The engine has no external force, so the constant force is applied through the channel
    (:func:`tibpm.laws.single.bond_creep_response`): each step the strain increment that brings
    the bond stress exactly to σ₀ is solved from the same Taichi update (it is linear in Δε),
    i.e. a dead load on the bond of an infinitely light particle. Checked over 5 retardation
    times, for both updates, with the compliance of the analysis layer: within 1e-3 (in fact
    ≈ 2.5e-4) of σ₀ J(t_n) at Δt = τ_min/400, the error being the loading step itself (the
    stress reaches σ₀ at t₁ = Δt, so the load acts from about Δt/2): against σ₀ J(t_n − Δt/2)
    it is below 1e-5.
    """
    from tibpm.laws.single import bond_creep_response

    for p in [{"k_m": 1.36e4, "mu_m": 1.325e5, "k_k": 3.24e4, "mu_k": 1.55e4},
              {"k_m": 5.03e5, "mu_m": 3.75e2, "k_k": 3.98e4, "mu_k": 77.86}]:
        arms = burgers_to_maxwell(p)
        dt = float(np.min(np.asarray(arms["mu"]) / np.asarray(arms["k"]))) / 400
        n = int(5 * p["mu_k"] / p["k_k"] / dt)
        sigma0 = 100.0
        t = np.arange(n) * dt
        ref = sigma0 * creep_compliance("burgers", p, t[1:])
        ref_mid = sigma0 * creep_compliance("burgers", p, t[1:] - 0.5 * dt)
        for integrator in INTEGRATORS:
            strain = bond_creep_response("burgers", p, np.full(n, sigma0), dt, integrator)
            assert strain[0] == 0.0
            assert rel_err(strain[1:], ref) < 1e-3, integrator
            assert rel_err(strain[1:], ref_mid) < 3e-7, integrator   # measured 9.6e-8


# ----------------------------------------------------------------------------- extremes

def test_stiff_arm_trapezoidal_rings_exponential_is_a_dashpot(taichi):
    """τ/Δt = 1e-3: after a step strain the trapezoidal arm's stress flips sign every step
    (amplification → −1) instead of relaxing; the L-stable arm follows σ = μ ε̇, with ε̇ the
    strain rate of each step, to round-off (measured 2.3e-16 of the largest stress; bound
    1e-13)."""
    from tibpm.laws import bond_response

    k, mu = 1e6, 1e-3
    params = {"k": [k], "mu": [mu], "k_e": 0.0}
    dt = 1e3 * mu / k
    hist = histories(400)
    s = bond_response("maxwell", params, hist["step"], dt, "trapezoidal")
    tail = s[1:200]
    assert np.all(np.sign(tail[1:]) == -np.sign(tail[:-1]))
    assert np.all(np.abs(tail[1:] / tail[:-1]) > 0.99)  # rings, hardly decays (exact: e^{-1000})
    for strain in hist.values():
        s = bond_response("maxwell", params, strain, dt, "exponential")
        dashpot = np.concatenate([[0.0], mu * np.diff(strain) / dt])
        assert np.max(np.abs(s - dashpot)) <= 1e-13 * np.max(np.abs(dashpot))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_elastic_limit_mu_to_infinity(taichi, integrator):
    """μ → ∞ (1e30 and inf): σ = k ε to 1e-9, for maxwell arms and for Burgers (σ = k_m ε)."""
    from tibpm.laws import bond_response

    strain = histories(500)["sine"]
    for mu in (1e30, math.inf):
        s = bond_response("maxwell", {"k": [3e4, 2e5], "mu": [mu, mu], "k_e": 1e3}, strain,
                          1e-4, integrator)
        assert rel_err(s, 2.31e5 * strain) < 1e-9
        s = bond_response("burgers", {"k_m": 4e4, "mu_m": mu, "k_k": 1e3, "mu_k": mu}, strain,
                          1e-4, integrator)
        assert rel_err(s, 4e4 * strain) < 1e-9


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_arm_vanishes_as_mu_to_zero(taichi, integrator):
    """μ → 0 (1e-300, subnormal): the arm carries no stress, nothing is NaN; Burgers with a
    vanishing Maxwell dashpot carries none either, with a vanishing Kelvin dashpot it becomes
    a Maxwell element of modulus k_m k_k/(k_m + k_k)."""
    from tibpm.laws import bond_response

    strain = histories(500)["ramp_hold"]
    dt = 1e-4
    keep = {"k": [2e4], "mu": [30.0], "k_e": 500.0}
    ref = bond_response("maxwell", keep, strain, dt, integrator)
    for mu0 in (1e-300, 5e-324):
        s = bond_response("maxwell", {"k": [1e5, 2e4], "mu": [mu0, 30.0], "k_e": 500.0},
                          strain, dt, integrator)
        assert np.all(np.isfinite(s))
        assert rel_err(s, ref) < 1e-12
        s = bond_response("burgers", {"k_m": 1e4, "mu_m": mu0, "k_k": 1e3, "mu_k": 1.0},
                          strain, dt, integrator)
        # bound: an underflow check (the stress of μ → 0 is 1e-301), not an accuracy
        assert np.all(np.isfinite(s)) and np.max(np.abs(s)) < 1e-290
        s = bond_response("burgers", {"k_m": 1e4, "mu_m": 30.0, "k_k": 1e3, "mu_k": mu0},
                          strain, dt, integrator)
        assert np.all(np.isfinite(s))
        if integrator == "exponential":
            series = {"k": [1e4 * 1e3 / 1.1e4], "mu": [30.0], "k_e": 0.0}
            assert rel_err(s, exact_piecewise_linear("maxwell", series, strain, dt)) < 1e-9


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_arm_becomes_a_dashpot_as_k_to_1e12(taichi, integrator):
    """k → 1e12 Pa: no NaN; under the L-stable update the arm is the dashpot σ = μ ε̇ (ε̇ the
    step's rate) and a Burgers body with k_m = 1e12 its exact response (the trapezoidal one
    rings about the same mean)."""
    from tibpm.laws import bond_response

    strain = histories(500)["ramp_hold"]
    dt = 1e-4
    mu = 10.0
    s = bond_response("maxwell", {"k": [1e12], "mu": [mu], "k_e": 0.0}, strain, dt, integrator)
    assert np.all(np.isfinite(s))
    dashpot = np.concatenate([[0.0], mu * np.diff(strain) / dt])
    if integrator == "exponential":
        assert np.max(np.abs(s - dashpot)) < 1e-9 * np.max(np.abs(dashpot))
    else:  # two-step means of the ringing stress are the dashpot's
        mean2 = 0.5 * (s[2:150] + s[1:149])
        assert np.allclose(mean2, dashpot[2:150], rtol=1e-6)
    p = {"k_m": 1e12, "mu_m": 50.0, "k_k": 3e3, "mu_k": 2.0}
    s = bond_response("burgers", p, strain, dt, integrator)
    assert np.all(np.isfinite(s))
    if integrator == "exponential":
        assert rel_err(s, exact_piecewise_linear("burgers", p, strain, dt)) < 1e-9


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_no_arm_is_a_spring(taichi, integrator):
    """N = 0: the maxwell law is the spring σ = k_e ε, exactly as the elastic law."""
    from tibpm.laws import bond_response

    strain = histories(300)["sine"]
    s = bond_response("maxwell", {"k": [], "mu": [], "k_e": 7.5e3}, strain, 1e-3, integrator)
    assert rel_err(s, 7.5e3 * strain) < 1e-13
    s = bond_response("elastic", {"k": 7.5e3}, strain, 1e-3, integrator)
    assert rel_err(s, 7.5e3 * strain) < 1e-13


# ----------------------------------------------------------------------------- bond_response

def test_bond_response_compiles_once_per_law_shape(taichi):
    """A loop over parameter sets and steps of one law shape reuses one kernel (coefficients
    go through a field), and a law object may be passed instead of a name."""
    from tibpm.laws import bond_response, make_law
    from tibpm.laws import single

    strain = histories(50)["sine"]
    bond_response("maxwell", MATERIAL_1, strain, 1e-4)
    before = dict(single._KERNELS)
    for scale in (0.5, 1.0, 2.0):
        p = {"k": [k * scale for k in MATERIAL_1["k"]], "mu": MATERIAL_1["mu"],
             "k_e": MATERIAL_1["k_e"]}
        for dt in (1e-5, 1e-4):
            for integrator in INTEGRATORS:
                s1 = bond_response("maxwell", p, strain, dt, integrator)
                s2 = bond_response(make_law("maxwell", p, integrator), None, strain, dt, None)
                assert np.array_equal(s1, s2)
    assert single._KERNELS.keys() == before.keys()
    assert all(single._KERNELS[k] is before[k] for k in before)
    assert bond_response("elastic", {"k": 1.0}, [0.0], 1.0).tolist() == [0.0]
    with pytest.raises(ValueError, match="dt"):
        bond_response("elastic", {"k": 1.0}, strain, 0.0)
    with pytest.raises(ValueError, match="k_e"):
        bond_response("maxwell", {"k": [1.0], "mu": [1.0]}, strain, 1.0)


# ----------------------------------------------------------------------------- moduli

@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_single_bond_moduli_of_material_1(taichi, integrator):
    """The steady oscillation of one bond gives material 1's G′, G″ at ω = 10 rad/s within
    2e-4 (G′, measured 7.3e-5) and 3e-6 (G″, measured 9.7e-7) at 2000 steps per period
    (started from the steady-state history is not needed: the transient is fitted out by
    running 10 τ_max first)."""
    from tibpm.laws import bond_response

    omega = 10.0
    period = 2 * np.pi / omega
    dt = period / 2000
    taus = np.asarray(MATERIAL_1["mu"]) / np.asarray(MATERIAL_1["k"])
    n_skip = int(np.ceil(10 * taus.max() / period))
    n = (n_skip + 2) * 2000 + 1
    t = np.arange(n) * dt
    eps0 = 1e-3
    s = bond_response("maxwell", MATERIAL_1, eps0 * np.sin(omega * t), dt, integrator)
    sel = slice(n_skip * 2000, n)
    a = np.column_stack([np.sin(omega * t[sel]), np.cos(omega * t[sel]), np.ones(n - n_skip * 2000)])
    coef = np.linalg.lstsq(a, s[sel], rcond=None)[0]
    g1, g2 = moduli("maxwell", MATERIAL_1, omega)
    assert abs(coef[0] / eps0 / g1 - 1) < 2e-4      # measured 7.3e-5
    assert abs(coef[1] / eps0 / g2 - 1) < 3e-6      # measured 9.7e-7
