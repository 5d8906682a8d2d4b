"""The oscillating layer with inertia: a viscoelastic layer held at
one face and displaced u₀ e^{iωt} at the other, numpy only.

Continuum: u(z) = u₀ sin(kz)/sin(kH), k = ω√(ρ/G*), apparent modulus at the driven face
σ_top/(u₀/H) = G* kH cot(kH); it passes through zero near Re kH = π/2 and has its pole (the
fixed–fixed resonance ω₁) at Re kH = π.

A bonded slab differs from that continuum in three ways, which :func:`slab_wave_modulus`
takes into account (each is of order L/H, L the particle spacing, and would otherwise shift
ω₁ by several per cent on a 12-layer slab):

1. **Boundary layer.** The slab's static modulus is β_slab G*_law, its bulk one β_bulk G*_law
   (β_slab > β_bulk in shear: the plates' held rotations stiffen the plate-side bonds, see
   tibpm.mechanics.micro_macro). The interior carries waves with the bulk modulus, so the layer
   is modelled as bulk material of the thickness H_eff = H β_bulk/β_slab that gives the slab's
   static stiffness (H_eff = H − L/2 for the cubic slab in shear; H_eff = H in compression).
2. **Plate-side mass.** The stress is the bond force on the plate particles; the mass of the
   plate particles is carried by the drive. The continuum layer of density ρ holds ρ A H_eff;
   the free particles hold M_free. Half the difference is the material beside the driven
   plate that the continuum moves but the bonds do not: its inertia ω² ΔM/2 · H/A is added
   back (ΔM = ρAH_eff − M_free; for the cubic slab half a particle per column, in shear a
   quarter).
3. **Dispersion.** A lattice of spacing L carries waves with ω = (2c/L) sin(kL/2): the
   wavenumber at a given ω is larger by a relative (kL)²/24 + O((kL)⁴) (a chain of springs:
   the simple cubic slab in compression; in shear the wave also turns the particles, which
   changes the (kL)² coefficient: not derived here, measured smaller in
   results/rheometer_inertia.md). At the resonance kH = π this shifts ω₁ down by
   π²/(24 (H/L)²): 0.34 % at H = 11 L. Not corrected: :func:`dispersion_bound` gives it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["layer_modulus", "slab_wave_modulus", "dispersion_bound"]


def layer_modulus(modulus, density: float, h: float, omega):
    """Apparent modulus σ_top/(u₀/H) (Pa, complex) of a continuum layer of complex modulus
    ``modulus`` (Pa, scalar or like omega), ``density`` (kg/m³), thickness ``h`` (m), driven at
    angular frequency ``omega`` (rad/s, array) at one face and held at the other: G* kH cot kH."""
    g = np.asarray(modulus, complex)
    w = np.asarray(omega, float)
    if density <= 0 or h <= 0:
        raise ValueError(f"density = {density}, h = {h}: both must be > 0")
    kh = w * np.sqrt(density / g) * h
    small = np.abs(kh) < 1e-6
    safe = np.where(small, 1.0, kh)
    return np.where(small, g * (1 - kh ** 2 / 3), g * safe / np.tan(safe))


def slab_wave_modulus(law_modulus, omega, density: float, h: float, area: float,
                      free_mass: float, slab_factor: float, bulk_factor: float):
    """Apparent modulus σ_top/(u₀/H) (Pa, complex) of a bonded slab between plates a distance
    ``h`` apart (m) with plate area ``area`` (m²): the continuum layer of bulk modulus
    ``bulk_factor`` × ``law_modulus`` (Pa, like omega), the sample's ``density`` (kg/m³), the
    effective thickness H β_bulk/β_slab (``slab_factor`` β_slab: the slab's static factor),
    plus the inertia of half the plate-side mass deficit (``free_mass``: the free particles'
    mass, kg). See the module docstring; exact for ω → 0 (β_slab G*_law)."""
    h_eff = h * bulk_factor / slab_factor
    w = np.asarray(omega, float)
    g_bulk = bulk_factor * np.asarray(law_modulus, complex)
    deficit = density * area * h_eff - free_mass
    return (h / h_eff) * layer_modulus(g_bulk, density, h_eff, w) + w ** 2 * 0.5 * deficit * h / area


def dispersion_bound(omega_over_omega1, layers_per_height):
    """Relative wavenumber excess (kL)²/24 of the lattice at ω/ω₁ (ω₁: kH = π) for a slab of
    H/L = ``layers_per_height`` spacings: the leading lattice-dispersion term."""
    kl = np.pi * np.asarray(omega_over_omega1, float) / np.asarray(layers_per_height, float)
    return kl ** 2 / 24


def resonance_frequency(omega, modulus) -> float:
    """Resonance ω_r (rad/s) of a driven-face modulus sampled at three or more ``omega``
    (rad/s) around it: the root of the in-phase compliance Re(1/G*) (zero at the fixed–fixed
    resonance of a lightly damped layer), from a quadratic through the samples, the root nearest
    their middle. Works alike on simulated and predicted samples, so that both carry the same
    interpolation error."""
    w = np.asarray(omega, float)
    y = (1.0 / np.asarray(modulus, complex)).real
    if len(w) < 3:
        raise ValueError(f"omega = {list(w)}: need at least three samples around the resonance")
    roots = np.roots(np.polyfit(w, y, 2))
    roots = roots[np.abs(roots.imag) < 1e-9 * np.abs(roots)].real
    inside = roots[(roots >= w.min()) & (roots <= w.max())]
    if len(inside) == 0:
        raise ValueError(f"Re(1/G*) has no root within ω = {w.min():g}…{w.max():g} rad/s")
    return float(inside[np.argmin(np.abs(inside - np.median(w)))])


def first_resonance(law_modulus_of, density: float, h: float, area: float, free_mass: float,
                    slab_factor: float, bulk_factor: float, samples: int = 20001) -> float:
    """ω (rad/s) of the largest |G*| of :func:`slab_wave_modulus` between 0.6 and 1.8 × the
    continuum estimate (π/H_eff)√(β_bulk |G*_law|/ρ) at the law's modulus at that estimate;
    ``law_modulus_of``: ω (rad/s, array) → G*_law (Pa, complex array)."""
    h_eff = h * bulk_factor / slab_factor
    guess = np.pi / h_eff * np.sqrt(bulk_factor * abs(law_modulus_of(np.array([1.0]))[0])
                                    / density)
    for _ in range(3):                       # the law's |G*| at the estimate, not at 1 rad/s
        guess = np.pi / h_eff * np.sqrt(bulk_factor * abs(law_modulus_of(np.array([guess]))[0])
                                        / density)
    w = np.linspace(0.6 * guess, 1.8 * guess, samples)
    g = slab_wave_modulus(law_modulus_of(w), w, density, h, area, free_mass, slab_factor,
                          bulk_factor)
    return float(w[np.argmax(np.abs(g))])
