"""Closed-form micro–macro factors of the simple cubic lattice (numpy only), and what a slab
factor costs when used in another geometry.

Setting (the ``oscillatory_shear`` scene): simple cubic lattice of spacing L (touching spheres,
L = 2r), nearest-neighbour bonds only, area A = πR_b² (``area_matched``: A = L²), normal
stiffness y_n = k A/L, tangential y_t = α k A/L, no bending/twisting moments; N layers along z,
layer 0 fixed, layer N−1 moved (the plates: translation prescribed, rotation held at zero),
periodic along x and y. β = (plate stress / plate strain) / k with the strain u_top/H,
H = (N − 1)L.

**Shear** (top layer moved by U along x). By lateral periodicity every layer z moves as a rigid
sheet: u_z along x and a rotation θ_z about y; write φ_z = Lθ_z. The engine's contact-point
kinematics (lever arms a_i = a_j = L/2) give, per column of one particle per layer:

- vertical bond z → z+1: tangential slip s_z = u_{z+1} − u_z − (φ_z + φ_{z+1})/2;
- in-layer bond along x: slip φ_z (both ends turn the same way; the ±y bonds turn about their
  own axis, which costs nothing without a twisting moment).

Energy per column E = ½ y_t [Σ_{z=0}^{N−2} s_z² + Σ_{z=0}^{N−1} φ_z²], φ_0 = φ_{N−1} = 0.
Force balance on the free layers makes every s_z equal to one s (the column's shear force is
F = y_t s); ∂E/∂φ_z = 0 on the N − 2 free layers gives φ_z = (s_{z−1} + s_z)/2 = s. Summing the
vertical bonds, U = Σ (s_z + (φ_z + φ_{z+1})/2) = (N − 1)s + (N − 2)s = (2N − 3)s, so
σ = F/L² = y_t U/((2N − 3)L²) and, with γ = U/((N − 1)L),

    β_shear = α (A/L²) (N − 1)/(2N − 3)      → α A/(2L²) as N → ∞ (bulk, θ = γ/2)

(5/9·α at N = 6). The plates' held rotation makes the two plate-side bonds stiffer (slip s + φ/2
instead of 2s): the slab is stiffer than the bulk by β/β_bulk − 1 = 1/(2N − 3), a boundary layer
equivalent to removing L/4 of bulk material at each plate.

**Compression** (top layer moved by U along z). By symmetry every layer moves as a sheet along z
without rotation; the lateral bonds keep their length (the cell is periodic and fixed laterally,
uniaxial strain) and carry no slip; each column is a chain of N − 1 springs y_n, so
σ = y_n U/((N − 1)L²) = k (A/L²) ε: β_compression = A/L² for every N and α (1 area-matched),
equal to the bulk uniaxial-strain factor. The cubic lattice's Poisson ratio is 0 (C12 = 0).

The bulk factors of any packing come from :func:`tibpm.mechanics.network_solver.bulk_factors`
(a static homogenisation); these closed forms are its check and the scene's.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cubic_slab_beta", "cubic_bulk_factors", "slab_calibration_error"]


def _check_layers(layers):
    n = np.asarray(layers)
    if np.any(n < 3) or np.any(n != np.round(n)):
        raise ValueError(f"layers = {layers}: expected whole numbers ≥ 3 (two plate layers and "
                         "at least one free layer)")
    return n.astype(float)


def cubic_slab_beta(layers, alpha: float = 1.0, mode: str = "shear",
                    area_over_length_squared: float = 1.0):
    """β of the cubic slab of ``layers`` = N particle layers (plates included), tangential
    factor ``alpha`` = α, ``mode`` "shear" or "compression", bond area over squared bond length
    A/L² (1 for area-matched bonds). Array ``layers`` gives an array. See the module docstring
    for the derivation."""
    n = _check_layers(layers)
    if alpha < 0:
        raise ValueError(f"alpha = {alpha}: expected α ≥ 0")
    if mode == "shear":
        return alpha * area_over_length_squared * (n - 1) / (2 * n - 3)
    if mode == "compression":
        return area_over_length_squared * np.ones_like(n)
    raise ValueError(f"mode = {mode!r}: expected 'shear' or 'compression'")


def cubic_bulk_factors(alpha: float = 1.0, area_over_length_squared: float = 1.0) -> dict:
    """Bulk factors of the infinite simple cubic lattice with free rotations, per unit law
    modulus: C11 = A/L², C12 = 0, C44 = αA/(2L²) (one cell in simple shear γ with rotation θ
    has energy ∝ (γ − θ)² + θ², least at θ = γ/2), bulk K = (C11 + 2C12)/3, ν = 0."""
    c = area_over_length_squared
    return {"shear_factor": alpha * c / 2, "uniaxial_strain_factor": c, "bulk_factor": c / 3,
            "poisson_ratio": 0.0}


def slab_calibration_error(slab_beta, bulk_factor):
    """Relative modulus error in a geometry governed by the bulk factor when the bond
    parameters were calibrated with a slab factor: k = G_target/β_slab, so the material
    responds with β_bulk·k = G_target·β_bulk/β_slab; returns β_bulk/β_slab − 1."""
    return np.asarray(bulk_factor, float) / np.asarray(slab_beta, float) - 1.0
