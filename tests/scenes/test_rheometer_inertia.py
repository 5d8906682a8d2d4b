"""The rheometer at the real density (``run.mass_scaling = false``), up to and past the first
resonance, against the standing-wave solution (physics.md, "oscillating layer"; with the slab's
boundary layer, plate-side mass and lattice dispersion of tibpm.mechanics.layer_wave) and the
exact linear lattice response (tibpm.mechanics.network_solver).

Facts checked, cubic 3×3×16 slab, a lossy generalized Maxwell law (k_e = 10 kPa, one arm
3 kPa, τ = 1 ms), shear and compression:
- |G*_sim − G*_wave|/|G*_wave| ≤ 1 % at ω = 0.3, 0.5, 0.8 ω₁ (G*_sim: σ_top/(u₀/H), no
  inertia correction);
- the first resonance (root of Re 1/G*, three frequencies around it) within 1 % of the wave
  prediction's;
- |G*_sim − G*_lattice|/|G*_lattice| ≤ 1 % at every frequency, resonance included (the engine
  against the exact discrete dynamics: masses, rotational inertia, bond stiffness);
- the lattice dispersion bound (kL)²/24 at ω₁ is below 0.2 % for 15 spacings.
"""

import tomllib

import numpy as np
import pytest

LAYERS = 16
LAW = {"k": [3000.0], "mu": [3.0], "k_e": 1.0e4}          # Pa, Pa·s, Pa
FRACTIONS = [0.3, 0.5, 0.8, 0.97, 1.0, 1.03]      # of the predicted first resonance
BOUND = 0.01


def _scene(mode, omegas=None):
    from tibpm.scenes.loader import find_scene, validate_scene

    with open(find_scene("oscillatory_shear"), "rb") as fh:
        data = tomllib.load(fh)
    data["packing"]["cells"] = [3, 3, LAYERS]
    data["law"] = {"name": "maxwell", **LAW}
    data["run"].update(mode=mode, mass_scaling=False, periods=20.0, skip_periods=12.0)
    if omegas is not None:
        data["run"]["omega"] = list(omegas)
    return validate_scene(data)


def _predicted_resonance(mode):
    """ω (rad/s) of the largest |G*_wave| near the continuum estimate, with the analytic slab β."""
    from tibpm.mechanics.layer_wave import first_resonance
    from tibpm.mechanics.micro_macro import cubic_bulk_factors, cubic_slab_beta
    from tibpm.analysis.viscoelastic import complex_modulus
    from tibpm.scenes import oscillatory_shear as osc

    system, h, area = osc.build_slab(_scene(mode))
    key = "shear_factor" if mode == "shear" else "uniaxial_strain_factor"
    return first_resonance(lambda w: complex_modulus("maxwell", LAW, w),
                           system.mass.sum() / np.prod(system.box_size), h, area,
                           system.mass[system.group == 0].sum(),
                           float(cubic_slab_beta(LAYERS, 1.0, mode)), cubic_bulk_factors()[key])


@pytest.mark.parametrize("mode", ["shear", "compression"])
def test_real_density_against_wave_and_lattice(taichi, tmp_path, mode):
    import xarray as xr

    from tibpm.mechanics.layer_wave import dispersion_bound, resonance_frequency
    from tibpm.scenes import oscillatory_shear as osc

    w1 = _predicted_resonance(mode)
    omegas = [f * w1 for f in FRACTIONS]
    ds = xr.open_dataset(osc.run(_scene(mode, omegas), tmp_path, progress=False,
                                 echo=None)).load()
    assert np.all(ds.mass_scaling.values == 1.0)
    assert np.all(ds.inertia_correction.values == 0.0)
    sim = ds.storage_modulus.values + 1j * ds.loss_modulus.values
    wave = ds.storage_modulus_wave.values + 1j * ds.loss_modulus_wave.values
    lattice = ds.storage_modulus_lattice.values + 1j * ds.loss_modulus_lattice.values
    err_wave = np.abs(sim - wave) / np.abs(wave)
    err_lattice = np.abs(sim - lattice) / np.abs(lattice)
    low = np.array(FRACTIONS) <= 0.8
    assert err_wave[low].max() <= BOUND, (mode, np.round(err_wave * 100, 3))
    assert err_lattice.max() <= BOUND, (mode, np.round(err_lattice * 100, 3))
    # past ω₁/2 the driven face's modulus has changed sign: the run really is dynamic
    assert sim[2].real < 0 and sim[0].real > 0
    near = slice(3, 6)
    res_sim = resonance_frequency(omegas[near], sim[near])
    res_wave = resonance_frequency(omegas[near], wave[near])
    assert abs(res_sim / res_wave - 1) <= BOUND, (mode, res_sim, res_wave)
    assert dispersion_bound(1.0, LAYERS - 1) < 2e-3
