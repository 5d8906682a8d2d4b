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

Each law owns its parameter schema (:class:`Param`: names, units, bounds), its validation, its
closed forms (G*, G(t), J(t), η₀) and its update; :mod:`tibpm.laws.registry` maps names to law
classes, and the scene schema, parameter files, :mod:`tibpm.analysis` and ``tibpm calibrate``
read that registry. The laws import no Taichi at import time and nothing of the analysis layer.

How to add a law
----------------
Write one file ``tibpm/laws/NAME.py`` with a subclass of :class:`BondLaw` that sets ``name``
(the scene's ``law.name``), ``parameters`` (a tuple of :class:`Param`, SI units "Pa" or
"Pa·s") and ``history_per_channel``, and implements ``coefficients(dt)`` (1-D float array),
``stability_terms(dt)`` ((spring Pa, dashpot Pa·s) as velocity Verlet sees them; see
:func:`tibpm.laws.base.flip_stiffness`), ``advance(h, de, coef)`` and ``stress_of(h)`` (plain
arithmetic on Taichi values, see :class:`BondLaw`), plus its closed forms: either
``as_maxwell_arms()`` when the law is a generalized Maxwell body (then G*, G(t), J(t), η₀ come
for free), or ``complex_modulus``, ``relaxation_modulus``, ``creep_compliance`` and
``zero_shear_viscosity`` (see :mod:`tibpm.laws.kelvin_voigt`). Add one line
``"NAME:ClassName"`` to ``BUILTIN_LAWS`` in :mod:`tibpm.laws.registry`; a law defined elsewhere
(a notebook, a test) is added with :func:`register_law`. Scenes, ``bond_response``,
``tibpm.analysis`` and ``tibpm calibrate --law NAME`` (a generic least-squares fit of the
closed-form G*, see :mod:`tibpm.analysis.fit_generic`) then work with it unchanged.
"""

from __future__ import annotations

from tibpm.laws.base import INTEGRATORS, BondLaw
from tibpm.laws.burgers import BurgersLaw
from tibpm.laws.kelvin_voigt import KelvinVoigtLaw
from tibpm.laws.maxwell import ElasticLaw, MaxwellLaw
from tibpm.laws.params import Param
from tibpm.laws.registry import LAWS, check_params, law_class, law_names, make_law, register_law
from tibpm.laws.single import bond_creep_response, bond_response

__all__ = ["LAWS", "INTEGRATORS", "BondLaw", "Param", "make_law", "law_class", "law_names",
           "register_law", "check_params", "bond_response", "bond_creep_response",
           "ElasticLaw", "MaxwellLaw", "BurgersLaw", "KelvinVoigtLaw"]
