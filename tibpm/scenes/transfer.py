"""Does a calibration transfer? Material moduli turned into bond parameters with a micro–macro
factor, then run in the fully periodic cell (scene ``periodic_cell``, oscillatory homogeneous
shear), whose G* is the bonded material's own (no plates, no boundary layer).

With the bulk factor (the packing's C66 per unit law modulus) the cell returns the material's
G*; with a slab's β (the rheometer's, carrying its plates' boundary layer) it returns
(C66/β) G*_material: the cubic slab of N = 6 layers (β = 5/9, α = 1) misses by −10 %.
:func:`calibration_factor` is the factor ``tibpm calibrate`` and the scenes use.
"""

from __future__ import annotations

import tempfile

import numpy as np


FACTOR_KINDS = ("bulk", "slab", "none")


def calibration_factor(kind: str, scene) -> tuple[float, str]:
    """(factor, what it is) that turns the material moduli into bond moduli for the packing
    and bonds of ``scene`` (a validated :class:`tibpm.scenes.schema.Scene`):

    - "bulk" (the default of ``tibpm calibrate`` and of ``law.moduli = "material"``): the
      packing made fully periodic, its shear factor (mean of C44, C55, C66 per unit law
      modulus, static homogenisation, tibpm.mechanics.network_solver): the material's own, so
      the calibration transfers to any geometry;
    - "slab": the shear β of the rheometer slab of that packing (plates = its bottom and top
      layers, their rotations held; the static solve the elastic β run measures within 0.1 %),
      which carries the plates' boundary layer;
    - "none": 1 (the material law taken as the bond law).
    """
    from tibpm.scenes import build as common

    if kind not in FACTOR_KINDS:
        raise ValueError(f"factor = {kind!r}: expected one of {', '.join(FACTOR_KINDS)}")
    if kind == "none":
        return 1.0, "none: the bond law is the material law"
    flags = common.bond_flags(scene)
    if kind == "bulk":
        from tibpm.mechanics.network_solver import bulk_factors

        periodic = (True, True, True)
        x, r, box = common.make_packing(scene, periodic)
        system = common.make_system(scene, x, r, box, None, periodic)
        value = bulk_factors(system, **flags).shear_factor
        return value, (f"bulk shear factor of scene {scene.name}'s packing made fully "
                       f"periodic ({system.n_particles} particles, α = {flags['alpha']:g})")
    from tibpm.scenes.rheometer_slab import PLATE_BOTTOM, PLATE_TOP, build_slab
    from tibpm.mechanics.network_solver import slab_response

    system, h, area = build_slab(scene)
    value = float(slab_response(system, PLATE_BOTTOM, PLATE_TOP, 0, h, area,
                                **flags).modulus.real)
    return value, (f"slab shear β of scene {scene.name}'s packing between plate layers "
                   f"(rotations held; H = {h:.4g} m, α = {flags['alpha']:g})")


def bond_params(law: str, material_params: dict, factor: float) -> dict:
    """Bond-law parameters: every stiffness and viscosity of the material law / ``factor``
    (the one home of that rule: :func:`tibpm.laws.scaling.scale_params`)."""
    from tibpm.laws.scaling import scale_params

    return scale_params(law, material_params, factor)


def _toml_value(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]" if isinstance(v, list) else repr(float(v))


def cell_complex_modulus(law: str, params: dict, omegas, overrides=()) -> dict:
    """G*(ω) (complex, Pa) of the periodic cell with bond law ``law``/``params`` at ``omegas``
    (rad/s), the scene ``periodic_cell`` with ``overrides`` (``section.key=value``); also the
    cell's shear factor C66 (static oracle of the same packing) and the record."""
    import xarray as xr

    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import periodic_cell

    sets = [f'law.name="{law}"'] + [f"law.{k}={_toml_value(v)}" for k, v in params.items()]
    sets += ["run.mode=oscillatory", f"run.omega={_toml_value([float(w) for w in omegas])}"]
    scene = load_scene("periodic_cell", list(overrides) + sets)
    with tempfile.TemporaryDirectory() as tmp:
        with xr.open_dataset(periodic_cell.run(scene, tmp, progress=False)) as ds:
            ds = ds.load()
    g = ds.storage_modulus.values + 1j * ds.loss_modulus.values
    return {"complex_modulus": np.asarray(g), "shear_factor": float(ds.shear_factor_oracle),
            "record": ds}
