"""Calibrate → process on a random packing: material 1's G′, G″ data calibrated with the bulk
factor of a random cup's own packing (``tibpm calibrate --factor-scene``: bond law = fitted
material law / C44 of the packing made periodic), the fitted bond law run in that frictionless
cup (``extrusion``, compression to 1.8 % strain; walls 1e10 Pa, whose contact compliance is
then negligible), against the exact prediction from the material law,
σ = factor/C44 × Boltzmann(G_material, ε(t)):

- factor = the sample's own walled factor (``cup.walled_strain_factor``: the static solve
  between rigid frictionless walls, its boundary layers included): within CHAIN_TOL
  (measured −0.31 … −0.64 % from t_c/4 to t_c);
- factor = C11 of the periodic bulk (``cup.uniaxial_strain_factor``, the layers left out):
  this 5 × 5 × 6 d sample (158 particles, seed 0) is +4.0 … +4.4 % off, outside 2 %; so
  dropping the layers (the walled factor replaced by C11) fails the first bound."""

import numpy as np
import xarray as xr

from tibpm.analysis.viscoelastic import MATERIAL_1, moduli
from tibpm.laws import make_law
from tibpm.mechanics.linear_prediction import compress_hold_knots, stress_history

D = 0.75e-3
BOX = (5, 5, 6)            # d: a small cup of the extrusion_random kind
CHAIN_TOL = 0.015          # measured at most 0.64 % (see the module docstring)
SCENE = """scene = "extrusion"
[packing]
kind = "random"
box = [{bx!r}, {by!r}, {bz!r}]
solid_fraction = 0.55
radius = 0.375e-3
seed = 0
[bonds]
lambda = 1.2
[run]
compress_time = 0.01
hold_time = 0.0
samples = 10
snapshots = 2
vtk = false
wall_modulus = 1.0e10
"""


def test_calibrated_random_cup_follows_its_walled_factor_not_the_bulk(taichi, tmp_path):
    from tibpm.cli.calibrate import main
    from tibpm.scenes import RUNNERS, cup
    from tibpm.scenes.loader import load_scene

    w = np.geomspace(0.6, 632.0, 12)
    gp, gpp = moduli("maxwell", MATERIAL_1, w)
    data = tmp_path / "m1.csv"
    data.write_text("omega,G',G''\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g}\n"
                                               for a, b, c in zip(w, gp, gpp)))
    path = tmp_path / "cup.toml"
    path.write_text(SCENE.format(bx=BOX[0] * D, by=BOX[1] * D, bz=BOX[2] * D))
    params = tmp_path / "bond.toml"
    assert main([str(data), "--law", "maxwell", "--arms", "4", "--factor-scene", str(path),
                 "--out", str(params)]) == 0
    scene = load_scene(str(path), [f"law.file={params}"])
    with xr.open_dataset(RUNNERS[scene.runner].run(scene, tmp_path, progress=False)) as ds:
        t, sigma = ds.time.values, ds.stress.values
        h = float(ds.attrs["bonded_height_m"])
    c11, c = cup.uniaxial_strain_factor(scene)
    c44 = float(np.mean(np.diag(c)[3:]))
    walled = cup.walled_strain_factor(scene)
    knots = compress_hold_knots(0.012 / h, 0.01)
    unit = stress_history(make_law("maxwell", MATERIAL_1), *knots, t, 1.0 / c44)
    late = t >= 0.01 / 4
    err = sigma[late] / (walled * unit[late]) - 1
    assert np.abs(err).max() < CHAIN_TOL, err
    bulk_err = sigma[late] / (c11 * unit[late]) - 1
    assert bulk_err.min() > 0.02, bulk_err
