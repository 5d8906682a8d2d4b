"""Analysis layer: closed-form law moduli, record post-processing and calibration.

Nothing here imports Taichi, so records can be analysed in a notebook without a simulator.
"""

from tibpm.analysis.viscoelastic import (burgers_to_maxwell, check_params, complex_modulus, creep_compliance,
                           dynamic_viscosity, moduli, relaxation_modulus, zero_shear_viscosity)

__all__ = ["moduli", "complex_modulus", "relaxation_modulus", "creep_compliance",
           "dynamic_viscosity", "zero_shear_viscosity", "burgers_to_maxwell", "check_params"]
