"""Material moduli turned into bond-law parameters: every stiffness and viscosity of the
material law divided by a micro–macro factor (the factor of a scene's packing:
:func:`tibpm.scenes.build.calibration_factor`). Moduli in Pa, viscosities in Pa·s."""

from __future__ import annotations


def bond_params(law: str, material_params: dict, factor: float) -> dict:
    """Bond-law parameters: every stiffness and viscosity of the material law / ``factor``
    (the one home of that rule: :func:`tibpm.analysis.calibrate.scale_params`)."""
    from tibpm.analysis.calibrate import scale_params

    return scale_params(law, material_params, factor)
