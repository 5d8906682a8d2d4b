"""The rheometer's sample-inertia correction tested by value: the default scene
(``oscillatory_shear`` as packaged: mass-scaled, ω₁/ω = 20) at its lowest and highest
frequency, with and without ``run.inertia_correction``, against the standing wave of the same
mass-scaled slab (tibpm.mechanics.layer_wave through :func:`inertia_predictions`, at the
run's density, with the slab's static β of the bond-network solve).

- the raw apparent modulus σ_top/(u₀/H) (the recorded one minus the correction) matches the
  wave's in both runs: measured 8.6e-7 and 6.0e-6 (the same with and without); bound 3e-5;
- with the correction, G*_sim/β matches the law: measured 3.3e-5 and 4.9e-5; bound 2e-4;
- the correction itself is the wave's inertia share Re(G*_wave) − β G′_law: measured within
  7e-4 of it (it moves G′ by 0.79 % and 1.40 %); bound 3e-3.
Planted fault caught: the correction dropped from G′ in ``measure_frequency`` (kept in β):
the raw modulus then off the wave by 0.79 % and 1.40 % (260× its bound)."""

import numpy as np
import pytest

OMEGAS = [0.6, 632.0]
RAW_BOUND = 3e-5
BOUND = 2e-4
SHARE_BOUND = 3e-3


def _run(tmp_path, corrected):
    import xarray as xr

    from tibpm.scenes import build as common
    from tibpm.scenes import oscillatory_shear as osc
    from tibpm.scenes.loader import load_scene

    scene = load_scene("oscillatory_shear", [f"run.omega={OMEGAS}",
                                             f"run.inertia_correction={str(corrected).lower()}"])
    ds = xr.open_dataset(osc.run(scene, tmp_path / str(corrected), progress=False,
                                 echo=None)).load()
    system, h, area = osc.build_slab(scene)
    law = common.scene_bond_law(scene)
    static = float(ds.static_micro_macro_factor)
    wave = osc.inertia_predictions(scene, system, h, area, 0, static, np.array(OMEGAS),
                                   law.complex_modulus(np.array(OMEGAS)),
                                   ds.mass_scaling.values)["wave"]
    return ds, wave, static


@pytest.mark.parametrize("corrected", [True, False])
def test_inertia_correction_against_the_standing_wave(taichi, tmp_path, corrected):
    ds, wave, static = _run(tmp_path, corrected)
    corr = ds.inertia_correction.values
    sim = ds.storage_modulus.values + 1j * ds.loss_modulus.values
    raw = sim - corr
    err_raw = np.abs(raw - wave) / np.abs(wave)
    assert err_raw.max() <= RAW_BOUND, np.round(err_raw * 100, 4)
    if not corrected:
        assert np.all(corr == 0.0)
        return
    beta = float(ds.micro_macro_factor)
    law = ds.storage_modulus_law.values + 1j * ds.loss_modulus_law.values
    err_law = np.abs(sim / beta - law) / np.abs(law)
    assert err_law.max() <= BOUND, np.round(err_law * 100, 4)
    share = static * law.real - wave.real          # what the sample's inertia takes off G′
    assert np.all(corr > 0.005 * ds.storage_modulus.values)
    assert np.abs(corr / share - 1).max() <= SHARE_BOUND, corr / share
