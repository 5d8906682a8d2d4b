"""Bond laws: a registry of linear viscoelastic laws behind one interface.

A law acts on one *channel* of a bond at a time: the normal extension, each Cartesian component
of the tangential displacement, of the bending rotation, and the twist. Per channel it keeps a
declared number of history scalars and maps a generalised strain increment Δe (m or rad) to a
generalised stress s (Pa·m or Pa·rad) from material moduli (k in Pa, μ in Pa·s). The bond force
or moment of a channel is s times the channel's geometry factor (A/L, αA/L, I/L or αJ/L, with
A = πR_b², I = πR_b⁴/4, J = 2I), so every law works in material units and one set of per-step
coefficients serves every bond whatever its length or radius.

Every law here is linear with a state-space update per step

    x^{n+1} = Φ x^n + g Δe,    s^{n+1} = c · x^{n+1},

whose coefficients depend only on the moduli and Δt; they live in a small Taichi field, so a
change of Δt never recompiles a kernel.
"""

from __future__ import annotations

from .base import INTEGRATORS, BondLaw
from .burgers import BurgersLaw
from .maxwell import ElasticLaw, MaxwellLaw

LAWS: dict[str, type[BondLaw]] = {"elastic": ElasticLaw, "maxwell": MaxwellLaw,
                                  "burgers": BurgersLaw}


def make_law(name: str, params: dict, integrator: str = "auto") -> BondLaw:
    """The law ``name`` with material parameters ``params`` (validated; errors name the key)."""
    if name not in LAWS:
        raise ValueError(f"law = {name!r}: expected one of {', '.join(LAWS)}")
    return LAWS[name](params, integrator)


def bond_response(law, params, strain, dt, integrator: str = "exponential"):
    """Stress history (Pa) of one bond under a prescribed normal strain history.

    strain: (n,) dimensionless strain, one value per step, the first the unstrained start
    (strain[0] is taken as the reference). dt: step in s. Returns (n,) stress in Pa, the first
    value 0. Runs the same Taichi channel update the scenes run (Taichi must be started, see
    :func:`tibpm.runtime.init_taichi`; it is started on the CPU in f64 if it is not).
    """
    from .single import bond_response as _bond_response

    return _bond_response(law, params, strain, dt, integrator)


__all__ = ["LAWS", "INTEGRATORS", "BondLaw", "make_law", "bond_response", "ElasticLaw",
           "MaxwellLaw", "BurgersLaw"]
