"""Does a calibration transfer? Material moduli turned into bond parameters with a micro–macro
factor (:func:`tibpm.scenes.build.calibration_factor`, :func:`tibpm.laws.scaling.scale_params`),
then run in the fully periodic cell (scene ``periodic_cell``, oscillatory homogeneous shear),
whose G* is the bonded material's own (no plates, no boundary layer).

With the bulk factor (the packing's C66 per unit law modulus) the cell returns the material's
G*; with a slab's β (the rheometer's, carrying its plates' boundary layer) it returns
(C66/β) G*_material: the cubic slab of N = 6 layers (β = 5/9, α = 1) misses by −10 %.
Runs in this process (no cluster).
"""

from __future__ import annotations

import tempfile

import numpy as np


def _toml_value(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]" if isinstance(v, list) else repr(float(v))


def cell_complex_modulus(law: str, params: dict, omegas, overrides=()) -> dict:
    """G*(ω) (complex, Pa) of the periodic cell with bond law ``law``/``params`` at ``omegas``
    (rad/s), the scene ``periodic_cell`` with ``overrides`` (``section.key=value``); also the
    cell's shear factor C66 (static oracle of the same packing) and the record."""
    import xarray as xr

    from tibpm.scenes import periodic_cell
    from tibpm.scenes.loader import load_scene

    sets = [f'law.name="{law}"'] + [f"law.{k}={_toml_value(v)}" for k, v in params.items()]
    sets += ["run.mode=oscillatory", f"run.omega={_toml_value([float(w) for w in omegas])}"]
    scene = load_scene("periodic_cell", list(overrides) + sets)
    with tempfile.TemporaryDirectory() as tmp:
        with xr.open_dataset(periodic_cell.run(scene, tmp, progress=False)) as ds:
            ds = ds.load()
    g = ds.storage_modulus.values + 1j * ds.loss_modulus.values
    return {"complex_modulus": np.asarray(g), "shear_factor": float(ds.shear_factor_oracle),
            "record": ds}
