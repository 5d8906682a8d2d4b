"""Calibration that transfers (tibpm.study.transfer_check): material 1's moduli turned into bond
parameters with the bulk factor and run in the fully periodic cell (oscillatory homogeneous
shear) give material 1's G* within 0.5 % (at 0.6 and 632 rad/s, the ends of its data); with the
default rheometer slab's β = 5/9 (cubic, N = 6, α = 1) the same cell gives (α/2)/(5/9) = 0.9 of
it: −10 %, the slab's boundary layer (within 0.5 % of that ratio)."""

import numpy as np

from tibpm.mechanics.micro_macro import cubic_slab_beta
from tibpm.laws.scaling import scale_params
from tibpm.study.transfer_check import cell_complex_modulus
from tibpm.analysis.viscoelastic import MATERIAL_1, complex_modulus

OMEGAS = [0.6, 632.0]       # rad/s
CELL = ["packing.cells=[3, 3, 3]"]   # cubic, α = 1: bulk shear factor C66 = 1/2


def test_bulk_factor_transfers_and_slab_beta_misses_by_its_boundary_layer(taichi):
    g_material = complex_modulus("maxwell", MATERIAL_1, OMEGAS)
    bulk = 0.5
    slab = float(cubic_slab_beta(6, 1.0, "shear"))
    for factor, expected in ((bulk, 1.0), (slab, bulk / slab)):
        cell = cell_complex_modulus("maxwell", scale_params("maxwell", MATERIAL_1, factor),
                                    OMEGAS, CELL)
        assert abs(cell["shear_factor"] - bulk) < 1e-12
        ratio = cell["complex_modulus"] / g_material
        assert np.all(np.abs(ratio - expected) < 1e-4 * expected), (factor, ratio)  # 2.2e-5


def test_scene_takes_material_moduli_with_the_bulk_factor(taichi, tmp_path):
    # law.moduli = "material": the scene divides material 1 by its packing's bulk factor itself
    import xarray as xr

    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import periodic_cell

    sets = CELL + ["run.mode=oscillatory", f"run.omega={OMEGAS}", 'law.moduli="material"']
    g_material = complex_modulus("maxwell", MATERIAL_1, OMEGAS)
    with xr.open_dataset(periodic_cell.run(load_scene("periodic_cell", sets), tmp_path,
                                           progress=False)) as ds:
        g = ds.storage_modulus.values + 1j * ds.loss_modulus.values
        # bond = 2 × mat (measured 2.2e-11 absolute on 5.6e4 Pa)
        assert np.allclose(ds.storage_modulus_law.values, 2 * g_material.real, rtol=1e-12, atol=0)
    assert np.all(np.abs(g / g_material - 1) < 1e-4), g / g_material   # measured 2.2e-5


def test_calibrate_writes_bond_parameters_with_the_bulk_factor_by_default(tmp_path, capsys):
    import json

    from tibpm.cli.calibrate import main
    from tibpm.analysis.viscoelastic import moduli

    w = np.geomspace(0.6, 632.0, 12)
    gp, gpp = moduli("maxwell", MATERIAL_1, w)
    data = tmp_path / "m1.csv"
    data.write_text("omega,G',G''\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n"
                                               for a, b, c in zip(w, gp, gpp)))
    slab = float(cubic_slab_beta(6, 1.0, "shear"))
    for extra, beta in (([], 0.5), (["--factor", "slab"], slab), (["--factor", "none"], 1.0),
                        (["--beta", "0.8"], 0.8)):
        assert main([str(data), "--law", "maxwell", "--arms", "4", "--json", *extra]) == 0
        d = json.loads(capsys.readouterr().out)
        assert abs(d["beta"] / beta - 1) < 1e-9, (extra, d["beta"], d["beta_kind"])
        assert abs(d["bond_params"]["k_e"] * beta / MATERIAL_1["k_e"] - 1) < 1e-12  # 4.2e-15


def test_material_moduli_refuse_a_parameter_file(tmp_path):
    import pytest

    from tibpm.io.paramfile import write_params
    from tibpm.scenes.loader import SceneError, load_scene
    from tibpm.scenes import build as common

    path = tmp_path / "bond.toml"
    write_params(path, "maxwell", MATERIAL_1)
    scene = load_scene("periodic_cell", [f'law.file="{path}"', 'law.moduli="material"'])
    with pytest.raises(SceneError, match="law.moduli"):
        common.scene_bond_law(scene)
    slab = load_scene("periodic_cell", ['law.moduli="material"', 'law.factor="slab"'])
    assert abs(common.bond_law_params(slab)["k_e"] * 0.6 / MATERIAL_1["k_e"] - 1) < 1e-9
