"""A cup scene run with a calibrated parameter file records the 95 % band of its exact
prediction from the calibration's covariance ([meta] covariance, tibpm calibrate). The band
(delta method, q ± t · sd) is checked against a Monte Carlo of the same covariance, and the
tiny extrusion run's measured plate stress against it."""

import numpy as np
import pytest
import xarray as xr

from tibpm.analysis import viscoelastic as ve
from tibpm.cli.calibrate import main as calibrate
from tibpm.io.paramfile import read_param_file
from tibpm.laws import make_law
from tibpm.mechanics import linear_prediction as pp
from tibpm.scenes import RUNNERS
from tibpm.scenes.cup import prediction_band
from tibpm.scenes.loader import load_scene

from factories import noisy_sweep_csv

M1 = ve.MATERIAL_1
OMEGA = np.geomspace(0.6, 632.4, 16)
SMALL_EXTRUSION = ["packing.cells=[2,2,6]", "packing.radius=0.5e-3", "run.compress_time=0.005",
                   "run.hold_time=0.02", "run.hold_mass_scaling=1.0", "run.samples=25",
                   "run.wall_modulus=1e9", "run.vtk=false"]


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    """A parameter file of material 1's sweep with 2 % noise (4 arms, bond law = material law,
    --factor none), holding its covariance."""
    folder = tmp_path_factory.mktemp("calibrated")
    data = noisy_sweep_csv(folder / "m1.csv", OMEGA, seed=21)
    out = folder / "m1.toml"
    assert calibrate([str(data), "--law", "maxwell", "--arms", "4", "--factor", "none",
                      "--out", str(out)]) == 0
    return out


def _ramp_hold(law, t, factor=1.0):
    knots_t, knots_e = pp.compress_hold_knots(0.012 / 0.005, 0.005)
    return pp.stress_history(law, knots_t, knots_e, t, factor)


def test_band_is_the_monte_carlo_spread_of_the_calibration(calibrated):
    """The delta-method band of the ramp-and-hold stress against 4000 draws of the log
    parameters from the file's covariance: its half-width / t equals the draws' standard
    deviation within 8 % at every time (measured: 4.1 % at most; the band's half-width is
    1.2-2.4 % of the stress). Planted: the band in log (q · exp(± t sd)) makes σ(0) = 0 a NaN,
    and the linear band without Student's t (q ± sd) is 2.07 times too narrow: both fail."""
    scene = load_scene("extrusion", SMALL_EXTRUSION + [f"law.file={calibrated}"])
    meta = read_param_file(calibrated)[2]
    assert scene.law_covariance == meta["covariance"]
    t = np.linspace(0.0, 0.025, 26)
    low, high, method = prediction_band(scene, lambda lw: _ramp_hold(lw, t))
    centre = _ramp_hold(make_law("maxwell", scene.law_params), t)
    assert "95 % band of law.file's calibration" in method
    assert np.all(np.isfinite(low)) and low[0] == high[0] == 0.0
    assert np.all(low[1:] < centre[1:]) and np.all(centre[1:] < high[1:])
    from scipy.stats import t as student_t

    cov = meta["covariance"]
    sd_band = (high - low) / 2 / student_t.ppf(0.975, cov["dof"])
    rng = np.random.default_rng(0)
    names = cov["names"]
    x0 = np.log([scene.law_params[n.split("[")[0]][int(n[n.index("[") + 1:-1])] if "[" in n
                 else scene.law_params[n] for n in names])
    draws = rng.multivariate_normal(x0, np.asarray(cov["log_covariance"]), 4000)
    runs = []
    for x in draws:
        p = {"k": list(np.exp(x[:4])), "mu": list(np.exp(x[4:8])), "k_e": float(np.exp(x[8]))}
        runs.append(_ramp_hold(make_law("maxwell", p), t))
    sd_mc = np.std(runs, axis=0)
    dev = np.abs(sd_band[1:] / sd_mc[1:] - 1)
    assert dev.max() < 0.08, dev.max()


def test_extrusion_run_records_the_band_beside_the_measurement(taichi, calibrated, tmp_path):
    """The tiny cup (2×2×6, 1.2 % strain in 5 ms, 20 ms held) with the calibrated file:
    stress_predicted_low/high bracket stress_predicted, and the measured plate stress lies in
    the band from t_c/4 on (measured: every sample; the scene's own deviation from the exact
    prediction, below 2 %, lies within the band's 1.2-2.4 % half-width here)."""
    scene = load_scene("extrusion", SMALL_EXTRUSION + [f"law.file={calibrated}"])
    ds = xr.open_dataset(RUNNERS[scene.runner].run(scene, tmp_path, progress=False))
    lo, hi = ds.stress_predicted_low.values, ds.stress_predicted_high.values
    pred, sigma = ds.stress_predicted.values, ds.stress.values
    late = ds.time.values >= 0.005 / 4
    assert np.all(lo[late] < pred[late]) and np.all(pred[late] < hi[late])
    assert np.all((lo[late] <= sigma[late]) & (sigma[late] <= hi[late]))
    assert "95 % band" in ds.stress_predicted_low.attrs["long_name"]


def test_gravity_flow_run_records_the_settlement_band(taichi, calibrated, tmp_path):
    """The 2×2×10 column under its own weight with the calibrated file: settlement_predicted's
    band is recorded and brackets it after t = 0 (the measured settlement follows the layered
    prediction, 0.9 of this one: tests/scenes/test_process_scenes.py)."""
    scene = load_scene("gravity_flow", ["packing.cells=[2,2,10]", "run.duration=0.05",
                                        "run.samples=10", "run.vtk=false",
                                        f"law.file={calibrated}"])
    ds = xr.open_dataset(RUNNERS[scene.runner].run(scene, tmp_path, progress=False))
    lo, hi = ds.settlement_predicted_low.values, ds.settlement_predicted_high.values
    pred = ds.settlement_predicted.values
    later = ds.time.values > 0
    assert np.all(lo[later] < pred[later]) and np.all(pred[later] < hi[later])
    assert np.all((hi[later] - lo[later]) / pred[later] < 0.1)
