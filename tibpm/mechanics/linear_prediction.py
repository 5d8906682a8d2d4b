"""Exact linear-viscoelastic predictions of a process's loading history (no Taichi).

Boltzmann superposition: the stress of a material point
whose strain follows ε(t) is

    σ(t) = ∫ M(t − s) dε(s),      M(t) = factor × G_law(t),

with G_law(t) = k_e + Σ k_i e^{−t/τ_i} the bond law's relaxation modulus (its Prony series,
from ``BondLaw.as_maxwell_arms``) and ``factor`` the network's static micro–macro factor of the
deformation mode the geometry imposes. The factor is the same at every time because every bond
component follows the same law (the correspondence principle): the network's stiffness is one
fixed elastic matrix C (per unit law modulus, :func:`tibpm.mechanics.network_solver.homogenise`)
times the law, so every mode's relaxation modulus is that mode's entry of C times G_law(t).

Which factor a geometry needs (:func:`mode_factor`):

- ``"shear"``: simple shear (rheometer gap, wall-bounded shear flow): C44 (mean of C44, C55, C66).
- ``"uniaxial_strain"``: compression with the lateral strain held at zero — a closed cup with
  frictionless walls, a laterally confined column settling under its own weight: the P-wave
  (confined) modulus M = C33 (mean of C11, C22, C33) = K + 4G/3 of an isotropic solid.
- ``"uniaxial_stress"``: compression or extension with free lateral faces (a free cylinder
  squeezed between frictionless plates): Young's modulus E = 1/S33, S = C⁻¹.
- ``"trouton"``: the extensional viscosity of an incompressible fluid, 3 × the shear factor
  (Trouton's ratio; E = 3G at ν = ½). A pair-bond network is not incompressible (ν ≤ 1/4), so
  this is the continuum estimate, not the network's own E.

For a piecewise-linear strain history (knots t_k, ε_k) the integral is exact: on a segment of
constant rate ε̇_j = (ε_{j+1} − ε_j)/(t_{j+1} − t_j),

    σ(t) = ε_0 M(t − t_0) + Σ_j ε̇_j [I(t − t_j) − I(t − t_{j+1})],
    I(s) = ∫_0^{max(s, 0)} M(u) du = factor × (k_e s + Σ μ_i (1 − e^{−s/τ_i})),

where the strain is held at ε_last after the last knot (a compress–hold history is 3 knots).

Creep of a laterally confined column (frictionless walls) under its own weight switched on at
t = 0: the strain at depth d is ρ g d × J_M(t), so the top settles by u_top(t) = ρ g H₀²/2 ×
J_M(t), with J_M = J_law/factor the uniaxial-strain creep compliance (1/M for an elastic M).

A volumetric term (an elastic bulk modulus K on the particles' volumes) in parallel
with the bonds adds its confined share K_c (Pa) to the relaxation modulus:
M(t) = factor × G_law(t) + K_c. The term has no history, so σ gains K_c ε(t) at every instant
(``bulk``), and the column's compliance is that of the arms factor × (k_e, k_i, μ_i) with
K_c added to the equilibrium spring (exact from its retardation spectrum,
:func:`tibpm.laws.arms.arms_creep`). Under an affine uniaxial strain the nodal-volume term's
K_c is K × (the tessellation's volume)/(bonded height × cup area) (:func:`tibpm.scenes.cup.
confined_term_modulus`): K itself in the bulk.

The source's heuristics beside these: the compression-phase viscosity μ′(ω = 2π ε̇) = G″/ω of
the law at that frequency, and the relaxation-phase η₀ = Σ μ_i. The exact start-up viscosity
of a constant-rate ramp is η⁺(t) = σ/ε̇ = I(t)/factor (per unit factor), which equals neither:
μ′(ω) is a steady oscillatory quantity, η⁺(t) a transient one that, with a spring k_e, grows
without bound as k_e t.
"""

from __future__ import annotations

import math

import numpy as np

from tibpm.laws.params import plain

__all__ = ["MODES", "mode_factor", "prony", "ramp_integral", "relaxation_modulus",
           "stress_history", "compress_hold_knots", "column_settlement",
           "elastic_column_settlement", "dynamic_viscosity", "zero_shear_viscosity",
           "startup_viscosity", "ramp_relaxation_limit", "relaxation_viscosity",
           "confined_arms", "layer_corrected_factor"]

#: deformation modes :func:`mode_factor` knows
MODES = ("shear", "uniaxial_strain", "uniaxial_stress", "trouton")


def mode_factor(stiffness, mode: str) -> float:
    """The static factor (macroscopic modulus per unit bond-law modulus) of ``mode`` from the
    network's (6, 6) Voigt stiffness per unit law modulus (``homogenise``; shear columns for
    engineering strains). See the module docstring for which geometry takes which mode."""
    c = np.asarray(stiffness, float)
    if c.shape != (6, 6):
        raise ValueError(f"stiffness: shape {c.shape}, expected the (6, 6) Voigt matrix")
    if mode == "shear":
        return float(np.mean(np.diag(c)[3:]))
    if mode == "uniaxial_strain":
        return float(np.mean(np.diag(c)[:3]))
    if mode == "uniaxial_stress":
        s = np.linalg.inv(c[:3, :3])
        return float(np.mean(1.0 / np.diag(s)))
    if mode == "trouton":
        return 3.0 * float(np.mean(np.diag(c)[3:]))
    raise ValueError(f"mode = {mode!r}: expected one of {', '.join(MODES)}")


def prony(law) -> tuple[float, np.ndarray, np.ndarray]:
    """(k_e Pa, k_i (N,) Pa, τ_i (N,) s) of the law's relaxation modulus; ValueError naming the
    law when it is not a sum of Maxwell arms (Kelvin–Voigt: a dashpot in parallel has a δ in
    G(t), no Prony series)."""
    arms = law.as_maxwell_arms()
    if arms is None:
        raise ValueError(f"law {law.name!r}: no relaxation modulus as Maxwell arms (Prony "
                         "series), so no exact process prediction")
    k = np.asarray(arms["k"], float)
    mu = np.asarray(arms["mu"], float)
    with np.errstate(divide="ignore"):
        tau = np.where(np.isinf(mu), np.inf, mu / np.where(k > 0, k, 1.0))
    return float(arms["k_e"]), k, tau


def _integral(k_e, k, tau, s):
    """∫_0^{max(s,0)} G_law (Pa·s), s array (s)."""
    s = np.maximum(np.asarray(s, float), 0.0)
    out = k_e * s
    for k_i, tau_i in zip(k, tau):
        if math.isinf(tau_i):   # a locked dashpot: a spring
            out = out + k_i * s
        else:
            out = out - k_i * tau_i * np.expm1(-s / tau_i)
    return out


def ramp_integral(law, t, factor: float = 1.0) -> np.ndarray:
    """I(t) = factor × ∫_0^t G_law(s) ds (Pa·s) = factor × (k_e t + Σ μ_i (1 − e^{−t/τ_i})),
    t (s) array; 0 for t ≤ 0."""
    return factor * _integral(*prony(law), t)


def relaxation_modulus(law, t, factor: float = 1.0) -> np.ndarray:
    """M(t) = factor × G_law(t) (Pa), t (s) ≥ 0."""
    k_e, k, tau = prony(law)
    t = np.asarray(t, float)
    g = np.full(t.shape, k_e)
    for k_i, tau_i in zip(k, tau):
        g = g + (k_i if math.isinf(tau_i) else k_i * np.exp(-t / tau_i))
    return factor * g


def stress_history(law, knot_times, knot_strains, t, factor: float = 1.0,
                   bulk: float = 0.0) -> np.ndarray:
    """σ(t) (Pa, shape of t) of the piecewise-linear strain history through the knots
    (t_k s increasing, ε_k), exact (Prony integrals, no quadrature): a jump ε_0 at t_0 when
    ε_0 ≠ 0, straight lines between the knots, held after the last; σ = 0 before t_0.
    ``bulk``: an elastic K_c (Pa) in parallel (a volumetric term's confined share), adding
    K_c ε(t)."""
    tk = np.asarray(knot_times, float)
    ek = np.asarray(knot_strains, float)
    if tk.ndim != 1 or tk.shape != ek.shape or len(tk) < 1:
        raise ValueError(f"knots: times {tk.shape} and strains {ek.shape} must be equal 1-D")
    if np.any(np.diff(tk) <= 0) or not np.all(np.isfinite(tk)):
        raise ValueError(f"knot_times = {list(tk)}: must increase strictly")
    k_e, k, tau = prony(law)
    t = np.asarray(t, float)
    sigma = np.where(t >= tk[0], ek[0] * relaxation_modulus(law, np.maximum(t - tk[0], 0.0)),
                     0.0)
    rates = np.diff(ek) / np.diff(tk)
    for j, rate in enumerate(rates):
        if rate != 0.0:
            sigma = sigma + rate * (_integral(k_e, k, tau, t - tk[j])
                                    - _integral(k_e, k, tau, t - tk[j + 1]))
    strain = np.where(t >= tk[0], np.interp(t, tk, ek), 0.0)
    return factor * sigma + float(bulk) * strain


def compress_hold_knots(rate: float, t_compress: float) -> tuple[np.ndarray, np.ndarray]:
    """Knots (times s, strains) of a ramp at ``rate`` (1/s) for ``t_compress`` (s) from rest,
    then held: ([0, t₁], [0, ε̇ t₁])."""
    if not t_compress > 0:
        raise ValueError(f"t_compress = {plain(t_compress)!r}: expected a positive duration in s")
    return np.array([0.0, t_compress]), np.array([0.0, rate * t_compress])


def confined_arms(law, factor: float, bulk: float = 0.0) -> dict:
    """The Maxwell arms (k_e Pa, k (N,) Pa, μ (N,) Pa·s) of M(t) = factor × G_law(t) + bulk:
    every modulus and viscosity × factor, ``bulk`` K_c (Pa) added to the equilibrium spring."""
    k_e, k, tau = prony(law)
    finite = np.isfinite(tau)
    k_e = k_e + float(np.sum(k[~finite]))   # a locked dashpot: a spring
    k, tau = k[finite], tau[finite]
    return {"k_e": factor * k_e + float(bulk), "k": list(factor * k),
            "mu": list(factor * k * tau)}


def column_settlement(law, density: float, g: float, height: float, t,
                      factor: float = 1.0, bulk: float = 0.0) -> np.ndarray:
    """Top settlement u_top(t) (m) of a laterally confined column (frictionless walls) of
    ``height`` H₀ (m) and bulk ``density`` ρ (kg/m³) under gravity ``g`` (m/s²) applied at
    t = 0: ρ g H₀²/2 × J_M(t), J_M the creep compliance of M(t) = factor × G_law(t) + bulk
    (``factor``: the uniaxial-strain factor M/k; ``bulk``: a volumetric term's K_c, Pa);
    J_law/factor without one."""
    t = np.asarray(t, float)
    if bulk:
        from tibpm.laws.arms import arms_creep

        j = np.asarray(arms_creep(confined_arms(law, factor, bulk), t), float)
    else:
        j = np.asarray(law.creep_compliance(t), float) / factor
    return density * g * height ** 2 / 2.0 * j


def elastic_column_settlement(density: float, g: float, height: float, modulus: float) -> float:
    """ρ g H₀²/(2M) (m): the equilibrium settlement of a confined elastic column."""
    if not modulus > 0:
        raise ValueError(f"modulus = {plain(modulus)!r}: expected M > 0 Pa")
    return density * g * height ** 2 / (2.0 * modulus)


def dynamic_viscosity(law, omega) -> np.ndarray:
    """μ′(ω) = G″(ω)/ω (Pa·s) of the law (the source's compression-phase estimate at
    ω = 2π ε̇)."""
    omega = np.asarray(omega, float)
    return np.asarray(law.complex_modulus(omega)).imag / omega


def zero_shear_viscosity(law) -> float:
    """η₀ = Σ μ_i (Pa·s): the source's relaxation-phase estimate."""
    return float(law.zero_shear_viscosity())


def startup_viscosity(law, t) -> np.ndarray:
    """η⁺(t) = σ/ε̇ (Pa·s) of a constant-rate ramp from rest, per unit factor: ∫_0^t G_law."""
    return ramp_integral(law, t)


def ramp_relaxation_limit(law, t_ramp: float) -> float:
    """lim of :func:`relaxation_viscosity` for an endless hold after a constant-rate ramp of
    ``t_ramp`` (s) from rest, per unit factor (Pa·s): Σ μ_i τ_i (1 − e^{−t_ramp/τ_i})/t_ramp
    (∫ over the hold of the arms' stress ε̇ μ_i e^{−s/τ_i}(1 − e^{−t_ramp/τ_i}), over ε̇ t_ramp).
    It is η₀ = Σ μ_i only when t_ramp ≪ every τ_i: arms faster than the ramp relax during it."""
    _, k, tau = prony(law)
    finite = np.isfinite(tau)
    k, tau = k[finite], tau[finite]
    return float(np.sum(k * tau * tau * -np.expm1(-t_ramp / tau)) / t_ramp)


def relaxation_viscosity(t, sigma, t_hold: float, strain_hold: float) -> float:
    """∫_{t_hold}^{t_end} (σ(t) − σ(t_end)) dt / ε_hold (Pa·s): the stress relaxed during a hold
    at strain ``strain_hold`` after ``t_hold`` (s), per unit strain; trapezoidal over the samples
    (t (n,) s, σ (n,) Pa). It tends to Σ μ_i (× factor) for a ramp short against every τ_i and a
    hold long against them; compare measured and predicted σ through this same function."""
    t, sigma = np.asarray(t, float), np.asarray(sigma, float)
    keep = t >= t_hold
    if keep.sum() < 2:
        raise ValueError(f"t_hold = {plain(t_hold)!r} s: fewer than two samples after it")
    if strain_hold == 0:
        raise ValueError("strain_hold = 0: nothing to relax")
    ts, ss = t[keep], sigma[keep]
    excess = ss - ss[-1]
    return float(np.sum(0.5 * (excess[1:] + excess[:-1]) * np.diff(ts)) / strain_hold)


def layer_corrected_factor(factor: float, height: float, area: float, perimeter: float,
                           end_layer: float, side_layer: float = 0.0) -> float:
    """The uniaxial-strain factor of a finite sample between walls: factor × (1 + ℓ_e/H +
    ℓ_s P/A), the periodic bulk's ``factor`` (M/k) with the walls' boundary layers added as
    the fractions of the sample they stiffen. ``height`` H (m): the distance the plate strain
    is taken over (the cup's centres' extent H_bond); ``end_layer`` ℓ_e (m): the bottom's and
    the plate's layers together, β(H) = factor (1 + ℓ_e/H) of a slab between them;
    ``area`` A (m²) and ``perimeter`` P (m): the cross-section and its walled length;
    ``side_layer`` ℓ_s (m): one side wall's layer, a column between two walls a width W
    apart having factor (1 + 2ℓ_s/W). First order in the layers (their overlap at the edges
    left out)."""
    for name, value in (("height", height), ("area", area)):
        if not value > 0:
            raise ValueError(f"{name} = {value!r}: expected a positive length or area (m, m²)")
    if perimeter < 0:
        raise ValueError(f"perimeter = {perimeter!r}: expected ≥ 0 m")
    return float(factor) * (1.0 + end_layer / height + side_layer * perimeter / area)
