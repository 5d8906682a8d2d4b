"""Kelvin–Voigt bond law: σ = k ε + μ ε̇, against analytic responses.

The oracles are written from the constitutive law, not from the law's code: the closed forms
against an ODE solution and the Laplace-domain identity, one bond through the scenes' Taichi
channel update (:func:`tibpm.laws.bond_response`) against σ = k ε + μ ε̇ at the step's mean
rate, the stable Δt of velocity Verlet on two particles against the spectral radius of the
step map and against the engine, the ``free_vibration`` scene against the damped oscillator,
and ``tibpm calibrate --law kelvin_voigt`` recovering k and μ.
"""

import json
import math

import numpy as np
import pytest

K, MU = 1.0e6, 5.0            # Pa, Pa·s (two 0.5 mm spheres: damping ratio ≈ 0.15)
PARAMS = {"k": K, "mu": MU}
R = 0.5e-3                    # m
DENSITY = 1000.0              # kg/m³


# ----------------------------------------------------------------------------- closed forms

def test_closed_forms():
    """G* = k + iωμ; G(t) = k (the μ δ(t) impulse left out); η₀ = μ' = μ at every ω; J(t)
    against scipy's solution of k ε + μ ε̇ = 1 from rest (rtol 1e-10)."""
    from scipy.integrate import solve_ivp

    from tibpm.analysis import viscoelastic as ve

    w = np.geomspace(1e-3, 1e6, 19)
    g = ve.complex_modulus("kelvin_voigt", PARAMS, w)
    assert np.array_equal(g.real, np.full(w.shape, K))
    assert np.allclose(g.imag, MU * w, rtol=1e-15, atol=0)
    assert ve.complex_modulus("kelvin_voigt", PARAMS, 2.0).shape == ()
    assert np.allclose(ve.dynamic_viscosity("kelvin_voigt", PARAMS, [0.0, 1.0, 1e5]), MU,
                       rtol=1e-15)
    assert ve.zero_shear_viscosity("kelvin_voigt", PARAMS) == MU
    t = np.linspace(0.0, 5 * MU / K, 41)
    assert np.array_equal(ve.relaxation_modulus("kelvin_voigt", PARAMS, t), np.full(t.shape, K))
    sol = solve_ivp(lambda _t, e: (1.0 - K * e) / MU, (0.0, t[-1]), [0.0], t_eval=t,
                    rtol=1e-12, atol=1e-20, method="DOP853")
    assert np.allclose(ve.creep_compliance("kelvin_voigt", PARAMS, t), sol.y[0],
                       rtol=1e-10, atol=1e-18)
    assert float(ve.creep_compliance("kelvin_voigt", PARAMS, 1e3)) == pytest.approx(1 / K)


@pytest.mark.parametrize("params, needle", [
    ({"k": 1.0}, "'mu'"), ({"k": -1.0, "mu": 1.0}, "'k'"), ({"k": 1.0, "mu": math.inf}, "'mu'"),
    ({"k": 1.0, "mu": 1.0, "k_e": 0.0}, "'k_e'"), ({"k": [1.0], "mu": 1.0}, "'k'")])
def test_parameters_are_checked_by_name(params, needle):
    from tibpm.laws import make_law

    with pytest.raises(ValueError, match=needle):
        make_law("kelvin_voigt", params)


# ----------------------------------------------------------------------------- one bond

def test_one_bond_constant_rate_and_oscillation(taichi):
    """Constant strain rate r: σ_n = k ε_n + μ r exactly (1e-12 relative). Sinusoid
    ε₀ sin ωt: the least-squares G′, G″ over whole periods equal the discrete closed form
    k + μω sin²x/x and μω sin x cos x/x, x = ωΔt/2 (the dashpot sees the step's mean rate,
    half a step late), to 1e-9, and the continuum G′ = k, G″ = μω to ωΔt/2 relative."""
    from tibpm.laws import bond_response

    dt, r, n = 1e-6, 3.0, 400
    eps = r * dt * np.arange(n)
    s = bond_response("kelvin_voigt", PARAMS, eps, dt)
    expected = K * eps + MU * r
    expected[0] = 0.0
    assert np.max(np.abs(s - expected)) <= 1e-12 * np.max(np.abs(expected))

    omega, eps0, per_period, periods = 2.0e4, 1e-3, 64, 4
    dt = 2 * math.pi / omega / per_period
    t = dt * np.arange(per_period * periods + 1)
    s = bond_response("kelvin_voigt", PARAMS, eps0 * np.sin(omega * t), dt)
    sel = slice(per_period, None)  # skip the first period (and the unloaded first sample)
    a = np.column_stack([np.sin(omega * t[sel]), np.cos(omega * t[sel])])
    (gp, gpp), *_ = np.linalg.lstsq(a, s[sel] / eps0, rcond=None)
    x = 0.5 * omega * dt
    assert gp == pytest.approx(K + MU * omega * math.sin(x) ** 2 / x, rel=1e-9)
    assert gpp == pytest.approx(MU * omega * math.sin(x) * math.cos(x) / x, rel=1e-9)
    assert abs(complex(gp, gpp) / complex(K, MU * omega) - 1) < x


def test_one_bond_creep(taichi):
    """A dead load σ₀ (bond_creep_response): ε(t) → σ₀ J(t), the backward-Euler creep of the
    dashpot, within 0.6 Δt/τ_r of the final strain (τ_r = μ/k)."""
    from tibpm.analysis.viscoelastic import creep_compliance
    from tibpm.laws.single import bond_creep_response

    tau_r = MU / K
    dt, n, sig0 = tau_r / 200, 1200, 1e3
    eps = bond_creep_response("kelvin_voigt", PARAMS, np.full(n, sig0), dt)
    exact = sig0 * creep_compliance("kelvin_voigt", PARAMS, dt * np.arange(n))
    err = np.max(np.abs(eps - exact)) / (sig0 / K)
    assert err < 0.6 * dt / tau_r and eps[-1] == pytest.approx(sig0 / K, rel=1e-2)


# ----------------------------------------------------------------------------- stability
# the two-sphere sample (radius R, DENSITY) of the bond-law stability tests
from factories import two_bonded_particles  # noqa: E402


def verlet_spectral_radius(y, c, m_red, dt):
    """Spectral radius of one kick-drift-kick step on (u, v, u_prev) of m* ü = −y u − c u̇,
    the dashpot rate being the step's (u − u_prev)/Δt."""
    def force(u, u_prev):
        return -(y * u + c * (u - u_prev) / dt) / m_red

    def one(state):
        u, v, u_prev = state
        v_half = v + 0.5 * dt * force(u, u_prev)
        u_new = u + dt * v_half
        return np.array([u_new, v_half + 0.5 * dt * force(u_new, u), u])

    return float(np.max(np.abs(np.linalg.eigvals(np.column_stack([one(e) for e in np.eye(3)])))))


def test_critical_step_is_the_exact_two_particle_limit():
    """critical_time_step = 2/(√(ω² + γ²/4) + γ/2), ω² = y/m*, γ = c/m* (the root of
    ω²Δt² + 2γΔt = 4), and the step map's spectral radius passes 1 there (1e-9), for damping
    ratios from 0.01 to 10."""
    from tibpm.laws import make_law
    from tibpm.mechanics.stable_dt import critical_time_step

    system = two_bonded_particles()
    g = np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    m_red = 1.0 / (1.0 / system.mass[0] + 1.0 / system.mass[1])
    for mu in (0.3, MU, 300.0, 3000.0):
        y, c = K * g, mu * g
        om2, gam = y / m_red, c / m_red
        closed = 2.0 / (math.sqrt(om2 + 0.25 * gam ** 2) + 0.5 * gam)
        est = critical_time_step(system, make_law("kelvin_voigt", {"k": K, "mu": mu}),
                                 tangential=False)
        assert est == pytest.approx(closed, rel=1e-9)
        assert om2 * est ** 2 + 2 * gam * est == pytest.approx(4.0, rel=1e-9)
        assert verlet_spectral_radius(y, c, m_red, est * (1 - 1e-6)) < 1.0
        assert verlet_spectral_radius(y, c, m_red, est * (1 + 1e-6)) > 1.0


def test_two_particles_stable_just_below_and_caught_just_above(taichi):
    """The engine: stretched by 1e-12 L, bounded for 20 000 steps at 0.99 × the limit;
    InstabilityError within 1 000 steps at 1.01 × (the growth, 12 % a step, is caught once the
    kinetic energy outgrows the run's reference by 1e8, which must happen before the particles
    cross and the large-amplitude motion saturates: hence the tiny stretch)."""
    from tibpm.laws import make_law
    from tibpm.engine import InstabilityError, Simulation
    from tibpm.mechanics.stable_dt import critical_time_step

    system = two_bonded_particles()
    law = make_law("kelvin_voigt", PARAMS)
    dt_c = critical_time_step(system, law, tangential=False)
    sim = Simulation(system, law, 0.99 * dt_c, tangential=False)
    stretch = 1e-12 * system.rest_length[0]

    def start(factor):
        sim.set_dt(factor * dt_c)
        sim.reset()
        x = system.position.copy()
        x[1, 0] += stretch
        sim.x.from_numpy(x)

    ext = []
    start(0.99)
    sim.run(20_000, every=100, check_every=50, dt_estimate=dt_c, on_sample=lambda s: ext.append(
        np.linalg.norm(np.diff(s.x.to_numpy(), axis=0)) - system.rest_length[0]))
    # bound: stability (no growth past the initial stretch), not an accuracy
    assert sim.step_count == 20_000 and np.max(np.abs(ext)) <= stretch
    start(1.01)
    with pytest.raises(InstabilityError) as err:
        sim.run(20_000, every=100, check_every=50, dt_estimate=dt_c)
    assert err.value.step < 1_000


# ----------------------------------------------------------------------------- scene

def test_free_vibration_scene_decays_at_the_damped_oscillator_rate(taichi, tmp_path):
    """``tibpm scene run free_vibration`` with the Kelvin–Voigt bond: the mean bond strain
    fitted to A e^{−λt} cos(ω_d t + φ) gives λ and ω_d of Verlet's recurrence
    u^{n+1} − 2u^n + u^{n−1} = −ω²Δt² u^n − γΔt (u^n − u^{n−1}) (|z| = √(1 − γΔt)) to 1e-9
    (measured 1e-14), and the continuum λ = γ/2, ω_d = √(ω² − γ²/4) within γΔt = 0.8 %
    (measured 0.40 % and 0.20 %: the decay is γΔt/2 fast)."""
    import xarray as xr
    from scipy.optimize import curve_fit

    from tibpm.cli.main import main
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes.free_vibration import build

    sets = ["law.name=kelvin_voigt", f"law.k={K}", f"law.mu={MU}", "time.safety_factor=0.015",
            "run.duration=4e-4", "run.samples=100000"]
    argv = ["scene", "run", "free_vibration", "--out", str(tmp_path), "--quiet"]
    assert main(argv + [a for s in sets for a in ("--set", s)]) == 0
    ds = xr.open_dataset(tmp_path / "free_vibration.nc")
    t, u = ds.time.values, ds.mean_bond_strain.values
    dt = float(ds.attrs["time_step_s"])
    assert ds.attrs["status"] == "complete" and "kelvin_voigt" in ds.attrs["law"]
    system, *_ = build(load_scene("free_vibration", sets))
    g = np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    m_red = 1.0 / (1.0 / system.mass[0] + 1.0 / system.mass[1])
    om2, gam = K * g / m_red, MU * g / m_red
    lam, om_d = 0.5 * gam, math.sqrt(om2 - 0.25 * gam ** 2)
    r = math.sqrt(1 - gam * dt)
    lam_discrete = -math.log(r) / dt
    om_discrete = math.acos((2 - om2 * dt ** 2 - gam * dt) / (2 * r)) / dt

    def model(tt, a, lam_, om_, phi):
        return a * np.exp(-lam_ * tt) * np.cos(om_ * tt + phi)

    (a, lam_fit, om_fit, phi), _ = curve_fit(model, t[2:], u[2:], p0=(u[0], lam, om_d, 0.0),
                                             xtol=1e-14, ftol=1e-14)
    assert lam_fit == pytest.approx(lam_discrete, rel=1e-9)
    assert om_fit == pytest.approx(om_discrete, rel=1e-9)
    assert gam * dt < 0.01
    assert lam_fit == pytest.approx(lam, rel=gam * dt)
    assert om_fit == pytest.approx(om_d, rel=gam * dt)


# ----------------------------------------------------------------------------- calibration

def test_calibrate_recovers_k_and_mu(tmp_path, capsys):
    """``tibpm calibrate --law kelvin_voigt`` (in-process) on synthetic G′ = k, G″ = μω:
    k and μ to 1e-8; with 2 % noise within 3 standard errors; the parameter file reads back."""
    from tibpm.cli.calibrate import main
    from tibpm.io.paramfile import read_params

    k, mu = 3.3e4, 120.0
    w = np.geomspace(0.5, 500.0, 25)
    rng = np.random.default_rng(3)
    for level in (0.0, 0.02):
        gp = k * (1 + level * rng.standard_normal(w.size))
        gpp = mu * w * (1 + level * rng.standard_normal(w.size))
        data = tmp_path / f"kv{level}.csv"
        data.write_text("omega [rad/s], G' [Pa], G'' [Pa]\n" + "".join(
            f"{a!r}, {b!r}, {c!r}\n" for a, b, c in zip(w.tolist(), gp.tolist(), gpp.tolist())))
        out = tmp_path / f"kv{level}.toml"
        rc = main([str(data), "--law", "kelvin_voigt", "--json", "--out", str(out)])
        cap = capsys.readouterr()
        assert rc == 0, cap.err
        d = json.loads(cap.out)
        fit, se = d["params"], d["standard_errors"]
        if level == 0.0:
            assert fit["k"] == pytest.approx(k, rel=1e-8) and fit["mu"] == pytest.approx(mu, rel=1e-8)
        else:
            # bound: three standard errors, a statistical check of the errors, not an accuracy
            assert abs(fit["k"] - k) < 3 * se["k"] and abs(fit["mu"] - mu) < 3 * se["mu"]
            assert 0 < se["k"] < 0.02 * k and 0 < se["mu"] < 0.02 * mu
        assert read_params(out) == ("kelvin_voigt", d["bond_params"])  # fit / bulk factor
