"""The contract every bond law follows (see :mod:`tibpm.laws`)."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from tibpm.laws.arms import arms_creep, arms_moduli, arms_relaxation, arms_zero_shear_viscosity
from tibpm.laws.params import Param, check_schema, omega_array, time_array

INTEGRATORS = ("exponential", "trapezoidal")


def held(e):
    """A Taichi value held in a local variable: for the plain-Python arithmetic of
    :meth:`BondLaw.advance`, whose expressions would otherwise be re-emitted at every use."""
    from taichi.lang import impl

    return impl.expr_init(e)


class BondLaw:
    """A linear viscoelastic bond law: its parameter schema, its closed forms and its per-step
    channel update.

    Subclasses set ``name``, ``parameters`` (a tuple of :class:`~tibpm.laws.params.Param`) and
    ``history_per_channel``, and implement :meth:`coefficients`, :meth:`stability_terms`,
    :meth:`advance` and :meth:`stress_of`. The closed forms (:meth:`complex_modulus`,
    :meth:`relaxation_modulus`, :meth:`creep_compliance`, :meth:`zero_shear_viscosity`) come
    from :meth:`as_maxwell_arms` when the law is a generalized Maxwell body; a law that is not
    (Kelvin–Voigt) returns None there and overrides them. Nothing here imports Taichi at
    import time.
    """

    name = "?"
    parameters: tuple[Param, ...] = ()
    history_per_channel = 1

    def __init__(self, params: dict, integrator: str = "auto"):
        self.params = self.check_params(params)
        if integrator == "auto":
            integrator = self.default_integrator()
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator = {integrator!r}: expected 'auto' or one of "
                             f"{', '.join(INTEGRATORS)}")
        self.integrator = integrator

    # ------------------------------------------------------------------ parameters
    @classmethod
    def check_params(cls, params: Mapping[str, Any]) -> dict[str, Any]:
        """A validated, normalised copy of ``params`` (floats, lists of floats, in schema
        order); ValueError naming the key and value otherwise."""
        return cls.check_consistency(check_schema(cls.name, cls.parameters, params))

    @classmethod
    def check_consistency(cls, params: dict[str, Any]) -> dict[str, Any]:
        """Checks across parameters (e.g. equal list lengths) on schema-checked ``params``."""
        return params

    @classmethod
    def n_parameters(cls, params: Mapping[str, Any]) -> int:
        """Number of free numbers in ``params`` (a list counts its length)."""
        return sum(len(params[p.name]) if p.vector else 1 for p in cls.parameters)

    @classmethod
    def to_vector(cls, params: Mapping[str, Any]) -> np.ndarray:
        """``params`` flattened in schema order, shape (n_parameters,)."""
        return np.array([x for p in cls.parameters
                         for x in (params[p.name] if p.vector else [params[p.name]])], float)

    @classmethod
    def from_vector(cls, x, like: Mapping[str, Any]) -> dict[str, Any]:
        """Inverse of :meth:`to_vector`; ``like`` gives the list lengths."""
        out, i = {}, 0
        for p in cls.parameters:
            n = len(like[p.name]) if p.vector else 1
            vals = [float(v) for v in x[i:i + n]]
            out[p.name] = vals if p.vector else vals[0]
            i += n
        return out

    @classmethod
    def units(cls, params: Mapping[str, Any]) -> list[str]:
        """The unit of each entry of :meth:`to_vector` ("Pa" or "Pa·s")."""
        return [p.unit for p in cls.parameters
                for _ in (params[p.name] if p.vector else [0])]

    @classmethod
    def fit_start(cls, omega, gp, gpp, like: Mapping[str, Any] | None = None) -> dict:
        """A starting point for a least-squares fit to G'(ω), G''(ω) (arrays (m,), rad/s and
        Pa): every modulus the data's median |G*| [Pa], every viscosity the median |G*|/ω
        [Pa·s]; a list parameter gets ``len(like[name])`` entries (1 without ``like``).
        A law may override it with a better guess."""
        mag = np.hypot(np.asarray(gp, float), np.asarray(gpp, float))
        scale = {"Pa": float(np.median(mag)), "Pa·s": float(np.median(mag / np.asarray(omega)))}
        out: dict[str, Any] = {}
        for p in cls.parameters:
            if p.unit not in scale:
                raise ValueError(f"law {cls.name!r} parameter {p.name!r}: unit {p.unit!r} has "
                                 "no fit start; give 'Pa' or 'Pa·s' or override fit_start")
            n = len(like[p.name]) if (like is not None and p.vector) else 1
            out[p.name] = [scale[p.unit]] * n if p.vector else scale[p.unit]
        return out

    # ------------------------------------------------------------------ closed forms
    def as_maxwell_arms(self) -> dict[str, Any] | None:
        """The exactly equal generalized Maxwell body ``{"k": [..], "mu": [..], "k_e": ..}``
        (Pa, Pa·s), or None when the law is not one."""
        return None

    def _arms(self, what: str) -> dict[str, Any]:
        arms = self.as_maxwell_arms()
        if arms is None:
            raise NotImplementedError(f"law {self.name!r} defines no {what}")
        return arms

    def complex_modulus(self, omega) -> np.ndarray:
        """G*(ω) = G' + iG'' [Pa] at ``omega`` [rad/s, >= 0], same shape."""
        gp, gpp = arms_moduli(self._arms("complex modulus"), omega_array(omega))
        return gp + 1j * gpp

    def relaxation_modulus(self, t) -> np.ndarray:
        """G(t) [Pa] at times ``t`` [s, >= 0], same shape."""
        return arms_relaxation(self._arms("relaxation modulus"), time_array(t))

    def creep_compliance(self, t) -> np.ndarray:
        """J(t) [1/Pa] at times ``t`` [s, >= 0], same shape."""
        return arms_creep(self._arms("creep compliance"), time_array(t))

    def zero_shear_viscosity(self) -> float:
        """η₀ = lim_{ω→0} G''(ω)/ω [Pa·s] (for a solid the low-frequency limit of μ', not a
        steady-shear viscosity)."""
        return arms_zero_shear_viscosity(self._arms("zero-shear viscosity"))

    def relaxation_times(self) -> list[float]:
        """τ_i = μ_i/k_i [s] of the equivalent Maxwell arms ([] when there is none): the slow
        transients a fit of a start-up response must allow for."""
        arms = self.as_maxwell_arms()
        return [] if arms is None else [m / k for k, m in zip(arms["k"], arms["mu"])]

    def elastic_modulus(self) -> float | None:
        """The modulus k [Pa] when the law is a plain spring at every ω, else None."""
        arms = self.as_maxwell_arms()
        return float(arms["k_e"]) if arms is not None and not arms["k"] else None

    # ------------------------------------------------------------------ the update
    def default_integrator(self) -> str:
        """The exponential (L-stable) update: stable and non-ringing on every arm, however
        short its relaxation time against Δt; the trapezoidal one only on request."""
        return "exponential"

    def coefficients(self, dt: float) -> np.ndarray:
        """Per-step coefficients (1-D float array) for step ``dt`` (s)."""
        raise NotImplementedError

    def stability_terms(self, dt: float) -> tuple[float, float]:
        """(spring modulus in Pa, dashpot viscosity in Pa·s) that the explicit integrator sees
        at step ``dt``: what sets the stable time step."""
        raise NotImplementedError

    def free_dashpot(self) -> float:
        """The viscosity (Pa·s) of a dashpot in parallel that no spring holds as Δt → 0 (a
        Kelvin–Voigt law's μ; 0 for a law of springs and Maxwell arms)."""
        return float(self.stability_terms(0.0)[1])

    def advance(self, h: list, de, coef) -> tuple[list, object]:
        """One step of one channel, written as plain arithmetic on Taichi values (called at
        compile time inside kernels, so the same code serves one bond or a vector of bonds):
        ``h`` the channel's ``history_per_channel`` values (scalars, or vectors holding that slot
        of several bonds), ``de`` the strain increment (m or rad, same shape), ``coef`` the
        step coefficients (indexable, scalars). Returns (new history values, new generalised
        stress); nothing is read or written here."""
        raise NotImplementedError

    def stress_of(self, h: list):
        """The generalised stress held by a channel's history values ``h``."""
        raise NotImplementedError

    def make_channel_funcs(self, hist, coef):
        """Taichi functions ``update(b, off, stride, de) -> s`` (advance one channel of bond b,
        whose history scalar h sits at ``hist[b, off + h*stride]``, by the strain increment
        ``de``, returning the new generalised stress) and ``stress(b, off, stride) -> s``, both
        built on :meth:`advance` and :meth:`stress_of`."""
        import taichi as ti

        hpc = self.history_per_channel
        advance, stress_of = self.advance, self.stress_of
        n_coef = coef.shape[0] if hasattr(coef, "shape") else coef.size

        @ti.func
        def update(b, off, stride, de):
            c = [coef[k] for k in ti.static(range(n_coef))]
            h = [hist[b, off + k * stride] for k in ti.static(range(hpc))]
            new, s = advance(h, de, c)
            for k in ti.static(range(hpc)):
                hist[b, off + k * stride] = new[k]
            return s

        @ti.func
        def stress(b, off, stride):
            return stress_of([hist[b, off + k * stride] for k in ti.static(range(hpc))])

        return update, stress

    def describe(self) -> str:
        pars = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"{self.name} ({self.integrator} update): {pars}"


def arm_coefficients(k, mu, dt, integrator):
    """Per-arm update s' = a s + b Δe of Maxwell arms (spring k [Pa] in series with dashpot
    μ [Pa·s]); arrays (n,) in, (a, b) arrays out.

    Exponential (exact for a constant strain rate over the step): with z = Δt/τ, τ = μ/k,
        a = e^{−z},  b = k (1 − e^{−z}) / z  (→ k as z → 0, → μ/Δt as z → ∞: a dashpot).
    Trapezoidal (Crank–Nicolson on ṡ/k + s/μ = ė):
        a = (1/k − Δt/2μ) / (1/k + Δt/2μ),  b = 1 / (1/k + Δt/2μ)
    (a → −1 as z → ∞: A-stable but not L-stable, the arm rings).
    Both are written with 1/k and 1/μ so that μ = ∞ (a spring) and k → ∞ (a dashpot) are exact
    limits without NaN.
    """
    k = np.asarray(k, dtype=float)
    mu = np.asarray(mu, dtype=float)
    with np.errstate(over="ignore", divide="ignore"):
        inv_mu = np.where(np.isinf(mu), 0.0, 1.0 / np.where(np.isinf(mu), 1.0, mu))
    if integrator == "exponential":
        z = dt * k * inv_mu
        a = np.exp(-z)
        small = z < 1e-8
        zs = np.where(small, 1.0, z)
        with np.errstate(over="ignore", invalid="ignore"):
            b = np.where(small, k * (1.0 - 0.5 * z), k * (-np.expm1(-z)) / zs)
        return a, b
    if integrator == "trapezoidal":
        h = 0.5 * dt * inv_mu  # inf for a subnormal μ: b = 0, a = −1 (no inf/inf)
        inv_k = 1.0 / k
        b = 1.0 / (inv_k + h)
        return 2.0 * inv_k * b - 1.0, b
    raise ValueError(f"integrator = {integrator!r}: expected one of {', '.join(INTEGRATORS)}")


def flip_stiffness(k, mu, dt, integrator):
    """Modulus (Pa) of Maxwell arms at the step-to-step flip mode: what an explicit step sees.

    Velocity Verlet goes unstable where an eigenvalue of its step map leaves the unit circle at
    −1 (the force flips sign every step). In that mode the strain is e^n = (−1)^n E and an arm
    updated as s' = a s + b Δe carries s^n = (−1)^n S with −S = a S − 2b E, i.e. it acts exactly
    as a spring of modulus K = S/E = 2b/(1 + a). So Verlet with any number of arms and springs
    loses stability where the network of these springs does, at Δt = 2/ω_max(K): exact for one
    bond between two particles.

    Trapezoidal: K = k_i, the glassy stiffness, whatever τ_i is.
    Exponential: with z = Δt/τ_i, K = k_i tanh(z/2)/(z/2), which goes from k_i (τ_i ≫ Δt) to
    2μ_i/Δt (τ_i ≪ Δt; the Verlet limit 2/ω then reads Δt < 2m/c_i, the dashpot limit).
    """
    k = np.asarray(k, dtype=float)
    mu = np.asarray(mu, dtype=float)
    if integrator == "trapezoidal" or k.size == 0:
        return k.copy()
    if integrator != "exponential":
        raise ValueError(f"integrator = {integrator!r}: expected one of {', '.join(INTEGRATORS)}")
    if float(dt) == 0.0:
        return k.copy()
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        h = 0.5 * float(dt) * (k / mu)  # z/2: 0 for μ = inf, inf for μ → 0
        small = h < 1e-4
        hs = np.where(small, 1.0, h)
        ratio = np.where(small, 1.0 - h * h / 3.0, np.tanh(hs) / hs)
    return k * ratio


def split_arms_for_stability(k, mu, dt, integrator):
    """(spring modulus, dashpot viscosity) of Maxwell arms as an explicit step sees them:
    (Σ :func:`flip_stiffness`, 0). Exact at the flip mode for both updates (an arm with
    τ_i ≪ Δt under the exponential update contributes 2μ_i/Δt, its dashpot limit); no separate
    dashpot term is needed.
    """
    return float(np.sum(flip_stiffness(k, mu, dt, integrator))), 0.0
