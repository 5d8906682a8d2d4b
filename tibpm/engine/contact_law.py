"""The contact law of touching spheres and walls: one home for its
formulas, on the host (numpy) and on Taichi. Hertz–Mindlin, no slip (LIGGGHTS ``hertz``,
LAMMPS ``granular hertz/material`` + ``mindlin``): overlap δ > 0, 1/R* = 1/R₁ + 1/R₂ (a wall:
1/R = 0), effective mass m*, a = √(R*δ):

- normal: F_n = (4/3) E* a δ − γ_n v_n, S_n = 2 E* a, γ_n = 2√(5/6) β √(S_n m*);
- tangential: ξ (m), the contact point's shear displacement, turned into the tangent plane and
  advanced by v_t Δt; F_t = −S_t ξ − γ_t v_t, S_t = 8 G* a, γ_t = 2√(5/6) β √(S_t m*), capped at
  μ max(F_n, 0) with ξ set back to the cap (as LAMMPS);
- β = −ln e / √(ln² e + π²) (e the restitution coefficient), 1/E* = Σ (1 − ν²)/E,
  1/G* = Σ 2(2 − ν)(1 + ν)/E.

Linear spring–dashpot: F_n = k_n δ − c_n v_n, c_n = 2ζ√(k_n m*), e = exp(−πζ/√(1 − ζ²)),
F_t = −k_t ξ − c_t v_t (c_t = 2ζ√(k_t m*)), the same cap. Rolling resistance (:class:`RollingResistance`): LAMMPS ``rolling sds`` (EPSD, Ai et al.,
Powder Technol. 206 (2011) 269): v_r = R* (ω₁ − ω₂) × n, ξ_r turned and advanced as ξ,
F_r = −k_r ξ_r − γ_r v_r, |F_r| ≤ μ_r max(F_n, 0), torque R* n × F_r; k_r default 2.25 μ_r² S_n,
γ_r = 2ζ_r√(k_r m*). Signs: n points from the other body to this particle, v_n = v_rel·n > 0
when separating; the force returned acts on this particle (the other body takes minus it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import taichi as ti

from tibpm.laws.params import plain

vec = ti.types.vector(3, ti.f64)
#: the damping prefactor 2√(5/6) of the Hertz model (LIGGGHTS, LAMMPS)
HERTZ_DAMPING = 2.0 * math.sqrt(5.0 / 6.0)


@dataclass(frozen=True)
class ContactMaterial:
    """A body's contact constants, SI units. E: Young's modulus (Pa); nu: Poisson ratio;
    restitution: e in (0, 1]; friction: Coulomb μ ≥ 0. For the linear model ``k_n``, ``k_t``
    (N/m) are the pair's stiffnesses (the pair takes the first body's values)."""

    E: float = 1.0e7
    nu: float = 0.3
    restitution: float = 1.0
    friction: float = 0.5
    k_n: float = 0.0
    k_t: float = 0.0

    def __post_init__(self):
        checks = (("E", self.E > 0), ("nu", -1.0 < self.nu < 0.5),
                  ("restitution", 0.0 < self.restitution <= 1.0),
                  ("friction", self.friction >= 0.0), ("k_n", self.k_n >= 0.0),
                  ("k_t", self.k_t >= 0.0))
        for name, ok in checks:
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(f"contact material {name} = {plain(value)!r} is out of range")


@dataclass(frozen=True)
class RollingResistance:
    """Rolling resistance (see the module text). friction: μ_r > 0 (-); stiffness: k_r (N/m),
    0 for 2.25 μ_r² S_n; damping: ζ_r ≥ 0 (-)."""

    friction: float
    stiffness: float = 0.0
    damping: float = 0.3

    def __post_init__(self):
        for name, ok in (("friction", self.friction > 0.0), ("stiffness", self.stiffness >= 0.0),
                         ("damping", self.damping >= 0.0)):
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise ValueError(f"rolling resistance {name} = {plain(value)!r} is out of range")

    def constants(self) -> list[float]:
        """[μ_r, k_r, ζ_r] for the kernels."""
        return [float(self.friction), float(self.stiffness), float(self.damping)]

    def stiffness_at(self, normal_stiffness: float) -> float:
        """k_r (N/m) at the normal tangent stiffness S_n (N/m)."""
        return self.stiffness or 2.25 * self.friction ** 2 * normal_stiffness


#: m r² / I of a solid sphere: the rolling spring's stiffness in the rotation's own terms
SPHERE_ROLL = 2.5


def damping_beta(e: float) -> float:
    """β = −ln e / √(ln² e + π²) ≥ 0 (0 for e = 1): the damping ratio of restitution e."""
    log_e = math.log(e)
    return -log_e / math.sqrt(log_e * log_e + math.pi * math.pi)


def pair_constants(a: ContactMaterial, b: ContactMaterial, model: str) -> list[float]:
    """The pair's constants, a list [E*, G*, β, μ, k_n, k_t] (Pa, Pa, -, -, N/m, N/m): E* and
    G* combined as above, the smaller restitution's β and the smaller friction of the two."""
    if model not in ("hertz", "linear"):
        raise ValueError(f"contact model = {model!r}: expected 'hertz' or 'linear'")
    e_star = 1.0 / ((1 - a.nu ** 2) / a.E + (1 - b.nu ** 2) / b.E)
    g_star = 1.0 / (2 * (2 - a.nu) * (1 + a.nu) / a.E + 2 * (2 - b.nu) * (1 + b.nu) / b.E)
    if model == "linear" and a.k_n <= 0.0:
        raise ValueError("the linear contact model needs k_n > 0 (N/m) in the material")
    return [e_star, g_star, damping_beta(min(a.restitution, b.restitution)),
            min(a.friction, b.friction), a.k_n, a.k_t]


def hertz_force(e_star: float, r_star: float, delta: float) -> float:
    """F_n = (4/3) E* √R* δ^{3/2} (N) of an elastic Hertz contact."""
    return 4.0 / 3.0 * e_star * math.sqrt(r_star) * delta ** 1.5


def hertz_contact_time(e_star: float, r_star: float, m_star: float, speed: float) -> float:
    """The duration (s) of an elastic Hertz impact at approach speed v:
    2.87 (m*² / (R* E*² v))^{1/5}."""
    return 2.87 * (m_star ** 2 / (r_star * e_star ** 2 * speed)) ** 0.2


def contact_omega(constants, model: str, r_star: float, m_star: float, overlap: float,
                  rolling: RollingResistance | None = None) -> float:
    """The highest angular frequency (rad/s) of a contact at overlap δ: √(S/m*) with S the
    largest of the normal and tangential tangent stiffnesses (Hertz: S_n = 2E*√(R*δ),
    S_t = 8G*√(R*δ); linear: k_n, k_t) and 2.5 k_r of rolling resistance (its spring acting
    on a solid sphere's rotation), raised by the damping ratio as for a bond
    (ω(ζ + √(1 + ζ²)), the Verlet limit of a damped oscillator being 2/that)."""
    e_star, g_star, beta, _, k_n, k_t = constants
    if model == "hertz":
        a = math.sqrt(r_star * overlap)
        s_n = 2 * e_star * a
        stiffness, zeta = max(s_n, 8 * g_star * a), HERTZ_DAMPING * beta / 2
    else:
        s_n = k_n
        stiffness, zeta = max(k_n, k_t), beta  # the linear dashpot's ζ is β
    if rolling is not None:
        k_r = SPHERE_ROLL * rolling.stiffness_at(s_n)
        if k_r > stiffness:
            stiffness, zeta = k_r, max(zeta, rolling.damping)
    omega = math.sqrt(stiffness / m_star)
    return omega * (zeta + math.sqrt(1 + zeta * zeta))


def build_contact_force(model: str, tangential: bool):
    """A Taichi function ``contact(c, delta, n, v_rel, r_star, m_star, xi, dt)`` of one
    contact: c the pair constants (6-vector, :func:`pair_constants`), δ > 0 the overlap (m), n
    the unit normal (toward this particle), v_rel (3,) m/s this body's contact-point velocity
    minus the other's, ξ (3,) m the tangential history. Returns (force on this particle (3,) N,
    new ξ)."""
    hertz = model == "hertz"

    @ti.func
    def contact(c, delta, n, v_rel, r_star, m_star, xi, dt):
        e_star, g_star, beta, mu, k_n, k_t = c[0], c[1], c[2], c[3], c[4], c[5]
        v_n = v_rel.dot(n)
        s_n, s_t, f_elastic, g_n, g_t = 0.0, 0.0, 0.0, 0.0, 0.0
        if ti.static(hertz):
            a = ti.sqrt(r_star * delta)
            s_n, s_t = 2.0 * e_star * a, 8.0 * g_star * a
            f_elastic = 4.0 / 3.0 * e_star * a * delta
            g_n = HERTZ_DAMPING * beta * ti.sqrt(s_n * m_star)
            g_t = HERTZ_DAMPING * beta * ti.sqrt(s_t * m_star)
        else:
            s_n, s_t = k_n, k_t
            f_elastic = k_n * delta
            g_n = 2.0 * beta * ti.sqrt(k_n * m_star)
            g_t = 2.0 * beta * ti.sqrt(k_t * m_star)
        f_n = f_elastic - g_n * v_n
        force = f_n * n
        new_xi = vec(0.0, 0.0, 0.0)
        if ti.static(tangential):
            v_t = v_rel - v_n * n
            # the history into the present tangent plane, its length kept
            old = xi.norm()
            turned = xi - xi.dot(n) * n
            size = turned.norm()
            if size > 0.0:
                turned = turned * (old / size)
            new_xi = turned + v_t * dt
            f_t = -s_t * new_xi - g_t * v_t
            cap = mu * ti.max(f_n, 0.0)
            size_t = f_t.norm()
            if size_t > cap:
                f_t = f_t * (cap / size_t) if size_t > 0.0 else f_t
                new_xi = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
                if s_t > 0.0:
                    new_xi = -(f_t + g_t * v_t) / s_t
            force += f_t
        return force, new_xi

    return contact


def history_width(rolling: RollingResistance | None) -> int:
    """Numbers of contact history a contact keeps: ξ (3) and with rolling resistance ξ_r (3)."""
    return 6 if rolling is not None else 3


def build_contact_response(model: str, tangential: bool, rolling: RollingResistance | None):
    """A Taichi function ``respond(c, cr, delta, n, v_rel, w_rel, r_star, m_star, h, dt)`` of
    one contact: c, δ, n, v_rel, R*, m* as for :func:`build_contact_force`, cr the rolling
    constants (3-vector, :meth:`RollingResistance.constants`; unused without rolling), w_rel
    (3,) rad/s this body's angular velocity minus the other's, h the contact history
    (:func:`history_width` numbers: ξ, then ξ_r). Returns (force on this body (3,) N, rolling
    torque on this body (3,) N·m (the other takes minus it), new h)."""
    contact = build_contact_force(model, tangential)
    hertz, rolls = model == "hertz", rolling is not None

    @ti.func
    def respond(c, cr, delta, n, v_rel, w_rel, r_star, m_star, h, dt):
        xi = vec(h[0], h[1], h[2])
        force, new_xi = contact(c, delta, n, v_rel, r_star, m_star, xi, dt)
        torque = vec(0.0, 0.0, 0.0)
        out = h * 1.0
        for q in ti.static(range(3)):
            out[q] = new_xi[q]
        if ti.static(rolls):
            mu_r, k_r, zeta = cr[0], cr[1], cr[2]
            if k_r == 0.0:
                s_n = c[4]
                if ti.static(hertz):
                    s_n = 2.0 * c[0] * ti.sqrt(r_star * delta)
                k_r = 2.25 * mu_r * mu_r * s_n
            g_r = 2.0 * zeta * ti.sqrt(k_r * m_star)
            v_r = r_star * w_rel.cross(n)
            old = vec(h[3], h[4], h[5])
            size = old.norm()
            turned = old - old.dot(n) * n
            if turned.norm() > 0.0:
                turned = turned * (size / turned.norm())
            xi_r = turned + v_r * dt
            f_r = -k_r * xi_r - g_r * v_r
            cap = mu_r * ti.max(force.dot(n), 0.0)
            if f_r.norm() > cap:
                f_r = f_r * (cap / f_r.norm())
                xi_r = -(f_r + g_r * v_r) / k_r
            torque = r_star * n.cross(f_r)
            for q in ti.static(range(3)):
                out[3 + q] = xi_r[q]
        return force, torque, out

    return respond
