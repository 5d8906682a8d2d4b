"""Burgers bond law: a Maxwell element (k_m, μ_m) in series with a Kelvin element (k_k ∥ μ_k)."""

from __future__ import annotations

import math

import numpy as np

from tibpm.laws.base import BondLaw, held, split_arms_for_stability
from tibpm.laws.params import Param, omega_array, time_array, plain


_RATE_MAX = 1e306  # modal rates (1/s) stay below this: a subnormal μ gives no inf/inf


def _inv(x):
    """1/x, 0 for x = inf, and at most 1e300 (a subnormal μ would overflow the seed's form)."""
    x = float(x)
    return 0.0 if np.isinf(x) else 1.0 / max(x, 1e-300)


def _floor_mu(mu, k_max):
    """μ raised, if need be, so that k/μ ≤ _RATE_MAX for every k ≤ k_max (one floor per
    dashpot keeps the ratios of the rates that share it: k_k/μ_k and k_m/μ_k)."""
    mu = float(mu)
    return max(mu, float(k_max) / _RATE_MAX)


def _phi(z):
    """(1 − e^{−z})/z, → 1 as z → 0 and 0 as z → ∞."""
    if z < 1e-8:
        return 1.0 - 0.5 * z
    return -math.expm1(-z) / z


def _exponential_modal(k_m, mu_m, k_k, mu_k, dt):
    """The exact (matrix-exponential) Burgers update, computed in the modal basis of the two
    equivalent Maxwell arms without cancellation or overflow (see burgers_coefficients)."""
    mu_m = _floor_mu(mu_m, k_m)
    mu_k = _floor_mu(mu_k, max(k_m, k_k))
    r_m = k_m / mu_m                         # Maxwell rate k_m/μ_m (0 for μ_m = ∞)
    r_k = k_k / mu_k                         # Kelvin rate k_k/μ_k
    c_k = k_m / mu_k                         # k_m/μ_k
    if c_k == 0.0:  # μ_k = ∞: the Kelvin element is rigid, u_k is frozen; s is one Maxwell arm
        a = math.exp(-dt * r_m)
        return np.array([a, 0.0, 0.0, 1.0, k_m * _phi(dt * r_m), 0.0])
    # rates x of the modes: x² − (r_m + r_k + c_k) x + r_m r_k = 0; x_f = r_m + q, with
    # p = r_k + c_k − r_m, q = (p + √(p² + 4 r_m c_k))/2 written without cancellation
    pp = r_k + c_k - r_m
    t = math.sqrt(r_m) * math.sqrt(c_k)
    sq = math.hypot(pp, 2.0 * t)             # x_f − x_s
    q = 0.5 * (sq + pp) if pp >= 0.0 else 2.0 * t * (t / (sq - pp))
    x_f = r_m + q
    x_s = r_k * (r_m / x_f)
    y = 1.0 + r_m / q                        # x_f / q
    rho = k_m * y * (y / k_k)                # G_f / G_s
    w_f = 1.0 / (1.0 + rho)                  # G_s / k_m
    w_s = 1.0 / (1.0 + 1.0 / rho) if rho > 0.0 else 0.0   # G_f / k_m
    a_s, a_f = math.exp(-dt * x_s), math.exp(-dt * x_f)
    d_a = -a_s * math.expm1(-dt * sq)        # a_s − a_f ≥ 0
    ph_s, ph_f = _phi(dt * x_s), _phi(dt * x_f)
    inv_h = k_m * y + k_k / y                # 1/H, H = c_s|c_f|/(c_s − c_f)
    p00 = w_f * a_s + w_s * a_f
    p11 = w_s * a_s + w_f * a_f
    p01 = d_a / (y / k_k + 1.0 / (k_m * y))
    p10 = d_a / inv_h
    g0 = k_m * (w_f * ph_s + w_s * ph_f)
    g1 = k_m * (ph_s - ph_f) / inv_h
    return np.array([p00, p01, p10, p11, g0, g1])


def burgers_coefficients(k_m, mu_m, k_k, mu_k, dt, integrator):
    """Coefficients (P00, P01, P10, P11, g0, g1) of the Burgers update in the state
    x = (s, u_k) (stress in Pa·m per unit geometry, Kelvin extension in m):

        s'   = P00 s + P01 u_k + g0 Δe
        u_k' = P10 s + P11 u_k + g1 Δe

    The two elements carry the same stress s; the strain splits as e = e_m + u_k with
        Maxwell: ė_m = ṡ/k_m + s/μ_m,      Kelvin: s = k_k u_k + μ_k u̇_k.

    Trapezoidal (Crank–Nicolson on both elements, the seed's update with f = −s). With
    A = 1 + k_kΔt/2μ_k, B = 1 − k_kΔt/2μ_k, q = Δt/2μ_k,
        C = q/A + 1/k_m + Δt/2μ_m,  D = q/A − 1/k_m + Δt/2μ_m:
    the Kelvin rule u_k' = (B u_k + q (s' + s))/A put into Δe = Δe_m + u_k' − u_k gives
        s' = (Δe + (1 − B/A) u_k − D s) / C.

    Exponential (L-stable; exact when the strain rate r = Δe/Δt is constant over the step).
    Eliminating u̇_k, the state obeys ẋ = M x + β r with
        M = [[−k_m(1/μ_m + 1/μ_k), k_m k_k/μ_k], [1/μ_k, −k_k/μ_k]],  β = (k_m, 0),
    so x' = e^{MΔt} x + (∫₀^Δt e^{Mτ} dτ) β Δe/Δt. M's eigenvalues are −x_s, −x_f, the rates
    1/τ₁, 1/τ₂ of the equivalent two Maxwell arms (G_s, G_f of burgers_to_maxwell), so e^{MΔt} → 0
    as Δt/τ → ∞ (no ringing). The update is computed in that modal basis: an eigenvector of M
    has u_k = c s with c_i = 1/(k_k − μ_k x_i), c_s > 0 > c_f, and G_s c_s + G_f c_f = 0, so with
    a_i = e^{−x_iΔt}, φ_i = (1 − a_i)/(x_iΔt), y = x_f/(x_f − r_m), r_m = k_m/μ_m,
    ρ = G_f/G_s = k_m y²/k_k, w_f = G_s/k_m = 1/(1 + ρ), w_s = G_f/k_m = ρ/(1 + ρ):
        P00 = w_f a_s + w_s a_f,   P11 = w_s a_s + w_f a_f,
        P01 = (a_s − a_f)/(y/k_k + 1/(k_m y)),   P10 = (a_s − a_f)/(k_m y + k_k/y),
        g0 = k_m (w_f φ_s + w_s φ_f),   g1 = k_m (φ_s − φ_f)/(k_m y + k_k/y).
    Every term is a sum of like-signed parts, so the coefficients are accurate to rounding for
    any stiffness ratio (scipy's expm of the augmented matrix lost up to 1e-10 of the scale on
    random sets over 6 decades and returned wrong or NaN coefficients beyond a stiffness ratio
    of about 1e17; the modal form matches a 60-digit matrix exponential to 4e-16).
    μ_m = ∞ (Zener solid: x_s = 0) comes out of the same formulas; μ_k = ∞ (rigid Kelvin
    element) is one Maxwell arm with u_k frozen.
    """
    imm, imk, ikm = _inv(mu_m), _inv(mu_k), _inv(k_m)
    if integrator == "trapezoidal":
        xk = 0.5 * k_k * dt * imk
        A, B, q = 1.0 + xk, 1.0 - xk, 0.5 * dt * imk
        C = q / A + ikm + 0.5 * dt * imm
        D = q / A - ikm + 0.5 * dt * imm
        p00, p01, g0 = -D / C, (2.0 * xk / A) / C, 1.0 / C
        p10 = (q / A) * (1.0 + p00)
        p11 = B / A + (q / A) * p01
        g1 = (q / A) * g0
        return np.array([p00, p01, p10, p11, g0, g1])
    if integrator == "exponential":
        return _exponential_modal(float(k_m), float(mu_m), float(k_k), float(mu_k), float(dt))
    raise ValueError(f"integrator = {integrator!r}")


class BurgersLaw(BondLaw):
    """Burgers law; history per channel (s, u_k); coefficients of :func:`burgers_coefficients`."""

    name = "burgers"
    parameters = (
        Param("k_m", "Pa", "Maxwell-element spring modulus"),
        Param("mu_m", "Pa·s", "Maxwell-element dashpot viscosity (inf: no flow)",
              allow_inf=True),
        Param("k_k", "Pa", "Kelvin-element spring modulus"),
        Param("mu_k", "Pa·s", "Kelvin-element dashpot viscosity (inf: Kelvin element rigid)",
              allow_inf=True),
    )
    history_per_channel = 2

    def as_maxwell_arms(self):
        return burgers_to_maxwell(self.params)

    def complex_modulus(self, omega):
        """G* = 1/J*, J* = 1/k_m + 1/(iωμ_m) + 1/(k_k + iωμ_k), via J' and J'' (NaN-free for
        μ = inf and ω = 0)."""
        w = omega_array(omega)
        k_m, mu_m, k_k, mu_k = (self.params[k] for k in ("k_m", "mu_m", "k_k", "mu_k"))
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            # Kelvin element: 1/(k_k + i w mu_k) = [1/(1+y^2) - i/(y + 1/y)] / k_k, y = w mu_k/k_k
            if math.isinf(mu_k):  # rigid Kelvin element at every omega
                y = np.full(w.shape, np.inf)
            else:
                y = w * (mu_k / k_k)
            inv_y = 1.0 / y
            j1 = 1.0 / k_m + 1.0 / (k_k * (1.0 + y * y))
            j2 = 1.0 / (k_k * (y + inv_y))
            if not math.isinf(mu_m):
                j2 = j2 + 1.0 / (w * mu_m)  # inf at w = 0
            # G* = 1/(J' - i J''): G' = 1/(J' + J''^2/J'), G'' = 1/(J'' + J'^2/J'')
            gp = 1.0 / (j1 + j2 * j2 / j1)
            gpp = 1.0 / (j2 + j1 * j1 / j2)
        return gp + 1j * gpp

    def creep_compliance(self, t):
        """J = 1/k_m + t/μ_m + (1 − e^{−k_k t/μ_k})/k_k (closed form)."""
        tt = time_array(t)
        k_m, mu_m, k_k, mu_k = (self.params[k] for k in ("k_m", "mu_m", "k_k", "mu_k"))
        return 1.0 / k_m + tt / mu_m - np.expm1(-tt * (k_k / mu_k)) / k_k

    def zero_shear_viscosity(self):
        """μ_m; if μ_m = inf, the low-frequency limit of the remaining Zener solid."""
        if not math.isinf(self.params["mu_m"]):
            return self.params["mu_m"]
        return super().zero_shear_viscosity()

    def coefficients(self, dt):
        p = self.params
        return burgers_coefficients(p["k_m"], p["mu_m"], p["k_k"], p["mu_k"], dt,
                                    self.integrator)

    def stability_terms(self, dt):
        """The flip-mode modulus of the update (see :func:`tibpm.laws.base.flip_stiffness`):
        k_m (the glassy modulus) for the trapezoidal update; for the exponential one, which is
        exactly the update of the equivalent Maxwell arms, their flip moduli plus k_e."""
        p = self.params
        if self.integrator == "trapezoidal":
            return float(p["k_m"]), 0.0
        arms = burgers_to_maxwell(self.params)
        spring, dashpot = split_arms_for_stability(arms["k"], arms["mu"], dt, self.integrator)
        return spring + float(arms["k_e"]), dashpot

    def advance(self, h, de, coef):
        s, u = h
        s_new = held(coef[0] * s + coef[1] * u + coef[4] * de)
        u_new = held(coef[2] * s + coef[3] * u + coef[5] * de)
        return [s_new, u_new], s_new

    def stress_of(self, h):
        return h[0]


def burgers_to_maxwell(params) -> dict:
    """The generalized Maxwell parameters equivalent to a Burgers body (exact).

    With finite μ_m, μ_k: two arms and k_e = 0.  1/τ₁, 1/τ₂ are the roots of
    μ_m μ_k x² − (μ_m k_k + μ_k k_m + μ_m k_m) x + k_m k_k = 0, and the arm moduli G₁, G₂ solve
    G₁ + G₂ = k_m, G₁τ₁ + G₂τ₂ = μ_m.  Arms are returned with τ₁ > τ₂.

    Limits: μ_k = inf gives one arm (k_m, μ_m); μ_m = inf gives the Zener solid
    k_e = k_m k_k/(k_m + k_k), one arm k_m²/(k_m + k_k) with τ = μ_k/(k_m + k_k); both inf give
    no arm and k_e = k_m.
    """
    p = BurgersLaw.check_params(params)
    k_m, mu_m, k_k, mu_k = p["k_m"], p["mu_m"], p["k_k"], p["mu_k"]
    if math.isinf(mu_k) and math.isinf(mu_m):
        return {"k": [], "mu": [], "k_e": k_m}
    if math.isinf(mu_k):
        return {"k": [k_m], "mu": [mu_m], "k_e": 0.0}
    if math.isinf(mu_m):
        k_e = k_m * k_k / (k_m + k_k)
        k1 = k_m * k_m / (k_m + k_k)
        return {"k": [k1], "mu": [k1 * mu_k / (k_m + k_k)], "k_e": k_e}
    # rates x = 1/tau: a x^2 - b x + c = 0, in terms of the element rates to avoid overflow
    # divide by mu_m mu_k:  x^2 - (k_k/mu_k + k_m/mu_k + k_m/mu_m) x + (k_m/mu_m)(k_k/mu_k) = 0
    r_m, r_k = k_m / mu_m, k_k / mu_k
    s = r_k + k_m / mu_k + r_m
    prod = r_m * r_k
    # s^2 - 4 prod written as a sum of positive terms (no cancellation)
    disc = (r_k + k_m / mu_k - r_m) ** 2 + 4.0 * r_m * k_m / mu_k
    x_fast = 0.5 * (s + math.sqrt(disc))
    x_slow = prod / x_fast
    tau1, tau2 = 1.0 / x_slow, 1.0 / x_fast
    # G1 (tau1 - tau2) = mu_m - k_m tau2
    g1 = (mu_m - k_m * tau2) / (tau1 - tau2)
    g2 = k_m - g1
    return {"k": [g1, g2], "mu": [g1 * tau1, g2 * tau2], "k_e": 0.0}


def maxwell_to_burgers(params) -> dict:
    """Inverse of ``burgers_to_maxwell`` for two arms with k_e = 0 (raises ValueError otherwise).

    k_m = G₁ + G₂, μ_m = G₁τ₁ + G₂τ₂; with S = 1/τ₁ + 1/τ₂ and P = 1/(τ₁τ₂):
    μ_k = μ_m k_m / (S μ_m − P μ_m²/k_m − k_m), k_k = P μ_m μ_k / k_m.
    """
    from tibpm.laws.maxwell import MaxwellLaw

    p = MaxwellLaw.check_params(params)
    if len(p["k"]) != 2 or p["k_e"] != 0.0:
        raise ValueError("maxwell_to_burgers needs exactly 2 arms and k_e = 0, got "
                         f"{len(p['k'])} arms and k_e = {plain(p['k_e'])!r}")
    (g1, g2), (m1, m2) = p["k"], p["mu"]
    if any(math.isinf(m) for m in (m1, m2)):
        raise ValueError("maxwell_to_burgers needs finite mu, got mu = "
                         f"{plain([m1, m2])!r}")
    x1, x2 = g1 / m1, g2 / m2
    k_m = g1 + g2
    mu_m = m1 + m2
    # denominator = S mu_m - P mu_m^2/k_m - k_m = g1 g2 (x1 - x2)^2 / (k_m x1 x2) >= 0
    den = g1 * g2 * (x1 - x2) ** 2 / (k_m * x1 * x2)
    if not den > 0:
        raise ValueError("two Maxwell arms with equal relaxation times are a single Maxwell "
                         "element: no finite Burgers equivalent")
    mu_k = mu_m * k_m / den
    k_k = x1 * x2 * mu_m * mu_k / k_m
    return {"k_m": k_m, "mu_m": mu_m, "k_k": k_k, "mu_k": mu_k}
