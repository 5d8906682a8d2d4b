"""Scene squeeze_flow with the bonded network (run.material = "bonds"), small: 216 particles of the gravity_flow fluid (material moduli, η₀ =
110 Pa·s) squeezed between frictionless plates from h₀ = 10 mm to h/h₀ = 0.5 (about half a
minute on 2 cores). What it achieves at this resolution: the volume within 0.35 % of V₀, and
F h²/(3 v V₀) 11 % above η₀ at h/h₀ = 0.9, 4 % above at 0.7 (the excess shrinks with the
particle size: results/flow_bonds.md).

Planted faults, each seen to fail here: the volume term's shell off (shell = 0: the centres'
hull held, the material's volume grows 6 %); no volume term (the sample compacts by 50 %)."""

import os

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes import RUNNERS
from tibpm.scenes.loader import SceneError, load_scene

SMALL = ["packing.cells=[6, 6, 6]", "packing.radius=0.8333333e-3", "run.final_gap_ratio=0.5",
         "run.samples=40", 'run.material="bonds"']


@pytest.fixture(scope="module")
def squeeze(taichi, tmp_path_factory):
    scene = load_scene("squeeze_flow", SMALL)
    path = RUNNERS[scene.runner].run(scene, tmp_path_factory.mktemp("squeeze"), progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_volume_is_held_through_the_squeeze(squeeze):
    assert squeeze.attrs["status"] == "complete"
    assert float(squeeze.gap[-1]) / squeeze.attrs["initial_gap_m"] == pytest.approx(0.5, rel=1e-12)
    assert float(squeeze.volume_deviation_max) < 0.012


def test_apparent_viscosity_is_near_the_zero_shear_viscosity(squeeze):
    eta0 = 110.0
    for tag, bound in (("90", 0.2), ("70", 0.12)):
        assert abs(float(squeeze[f"apparent_viscosity_at_{tag}"]) / eta0 - 1) < bound
    # the Lodge reference beside it, as the physics reference quotes it for this fluid
    np.testing.assert_allclose([float(squeeze.apparent_viscosity_lodge_at_90),
                                float(squeeze.apparent_viscosity_lodge_at_70)],
                               [108.6, 108.2], atol=0.06)
    # the radius grows as the volume is held: R/R₀ ≈ (h₀/h)^½
    r = squeeze.radius.values
    assert r[-1] / r[0] == pytest.approx(np.sqrt(2.0), rel=0.05)


def test_rebuilds_need_the_nodal_term():
    with pytest.raises(SceneError, match="retessellate_strain"):
        load_scene("squeeze_flow", SMALL + ['volumetric.kind="bonds"'])


def test_predictions_need_material_moduli():
    with pytest.raises(SceneError, match="material"):
        load_scene("squeeze_flow", SMALL + ['law.moduli="bond"'])


def test_renewal_needs_contacts_between_every_pair():
    with pytest.raises(SceneError, match="exclude_bonded"):
        load_scene("squeeze_flow", SMALL + ["renewal.stretch=0.1", 'contacts.model="hertz"'])


def test_renewal_is_refused_where_no_runner_builds_it():
    for name in ("oscillatory_shear", "periodic_cell", "free_vibration", "gravity_flow"):
        with pytest.raises(SceneError, match="renewal"):
            load_scene(name, ["renewal.stretch=0.1"])


def test_without_renewal_nothing_of_it_is_built():
    from tibpm.engine.terms.renewal import BondRenewal
    from tibpm.scenes.squeeze_flow import describe_terms, plan_squeeze

    scene = load_scene("squeeze_flow", SMALL)
    plan = plan_squeeze(scene)
    assert plan.renewal is None and plan.slots is plan.system
    assert not any(isinstance(t, BondRenewal) for t in plan.terms)
    assert not any("renewal" in line for line in describe_terms(scene))
    renewed = plan_squeeze(load_scene("squeeze_flow", SMALL + ["renewal.stretch=0.1",
                                                               "renewal.capacity=1.5"]))
    assert renewed.slots.n_bonds == renewed.system.n_bonds + int(np.ceil(0.5 * renewed.system.n_bonds))
    assert renewed.renewal.every == renewed.volumetric.every


#: bond renewal with a contact core (the rule results/flow_bonds.md measures): bonds past 10 % strain
#: or beyond the bonding distance break and re-form stress-free; contacts between every pair
#: touching at 0.7 (r_i + r_j) keep pairs from passing through
RENEWAL = ["renewal.stretch=0.1", "renewal.lambda=1.2", "renewal.break_beyond_reach=true",
           'contacts.model="hertz"', "contacts.tangential=false", "contacts.exclude_bonded=false",
           "contacts.reach=0.7", "contacts.max_overlap=0.1", "contact_material.E=1e5",
           "contact_material.restitution=0.5", "time.safety_factor=0.35"]


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"), reason="about a minute: set TIBPM_SLOW=1")
def test_renewed_network_squeeze_is_bounded_as_measured(taichi, tmp_path):
    """The 216-particle squeeze to h/h₀ = 0.5 with renewal (15887 steps): measured F h²/(3 v V₀)
    102.8, 110.6, 72.0 Pa·s at h/h₀ = 0.9, 0.7, 0.5 (−6.5, +0.5, −35 % of η₀: the renewed
    network is not yet the fluid the must-show asks, results/flow_bonds.md), the volume within
    0.18 %, no pair closer than 0.63 (r_i + r_j), 1419 bonds renewed, the coordination
    within 23 % of its start. Bounds a few times those; renewal off fails the count."""
    scene = load_scene("squeeze_flow", SMALL + RENEWAL)
    path = RUNNERS[scene.runner].run(scene, tmp_path, progress=False)
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    assert ds.attrs["status"] == "complete"
    assert float(ds.volume_deviation_max) < 0.006
    for tag, bound in (("90", 0.2), ("70", 0.3), ("50", 0.5)):
        assert abs(float(ds[f"apparent_viscosity_at_{tag}"]) / 110.0 - 1) < bound, tag
    assert float(ds.closest_approach.min()) > 0.5               # no pair passed through
    assert int(ds.renewal_broken[-1]) > 500                     # the network renewed
    z = ds.coordination.values
    assert np.all(np.abs(z / z[0] - 1) < 0.4)
