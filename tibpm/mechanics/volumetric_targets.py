"""The volumetric term's bulk modulus from a target Poisson ratio, numpy/scipy only: the
static homogenisation (:func:`tibpm.mechanics.network_solver.bulk_factors` with the term) of the
packing itself, since on a random packing the term also stiffens shear a little (its
neighbourhoods are not exactly isotropic and the non-affine relaxation couples it to the
bonds), so K and the bonds' modulus must be solved together.

Everything is homogeneous of degree one in (k, K) (k the bond law's modulus): the factors
depend only on r = K/k. ν(r) rises from the bonds' own ν(0) towards ½; the root of
ν(r) = target is found by Brent's method in log r. Then k = G_target / shear_factor(r) and
K = r k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from tibpm.mechanics.network_solver import BulkFactors, bulk_factors
from tibpm.laws.params import plain


@dataclass(frozen=True)
class VolumetricTarget:
    """bulk_ratio r = K/k; factors: the packing's :class:`BulkFactors` per unit k with the
    term at r."""

    bulk_ratio: float
    factors: BulkFactors

    def parameters(self, shear_modulus: float) -> tuple[float, float]:
        """(k, K) in Pa giving the material ``shear_modulus`` G (Pa) at this ν."""
        k = float(shear_modulus) / self.factors.shear_factor
        return k, self.bulk_ratio * k


def bulk_ratio_for_poisson(system, poisson_ratio: float, alpha: float = 1.0,
                           tangential: bool = True, moments: bool = False,
                           weights: str = "lps", xtol: float = 1e-10) -> VolumetricTarget:
    """r = K/k at which the fully periodic ``system`` has Poisson's ratio ``poisson_ratio``
    (:attr:`BulkFactors.poisson_ratio`, uniaxial stress along the box axes)."""
    nu = float(poisson_ratio)
    if not (0.0 <= nu < 0.5):
        raise ValueError(f"volumetric poisson_ratio = {plain(poisson_ratio)!r}: expected 0 ≤ ν "
                         "< 0.5")

    def factors(r):
        return bulk_factors(system, alpha, tangential, moments, bulk_ratio=r,
                            volumetric_weights=weights)

    base = factors(0.0)
    if nu < base.poisson_ratio:
        raise ValueError(f"volumetric poisson_ratio = {nu:g}: the bonds alone give ν = "
                         f"{base.poisson_ratio:.4g} on this packing (α = {alpha:g}); a term that "
                         "stiffens the bulk only raises it: choose ν above that, or a larger α")
    if nu == base.poisson_ratio:
        return VolumetricTarget(0.0, base)
    hi = 1.0
    while (top := factors(hi).poisson_ratio) < nu:
        hi *= 10.0
        if hi > 1e6:
            raise ValueError(f"volumetric poisson_ratio = {nu:g}: not reached on this packing "
                             f"(ν = {top:.4g} at K = 1e6 k, weights {weights!r}): the particles' "
                             "dilatations relax by non-affine motion")
    log_r = brentq(lambda s: factors(np.exp(s)).poisson_ratio - nu, np.log(hi) - 30.0,
                   np.log(hi), xtol=xtol)
    r = float(np.exp(log_r))
    return VolumetricTarget(r, factors(r))
