"""Scene gravity_flow with the material carried by the kernel stress (run.material =
"kernel_stress"): scenes/gravity_flow_outlet_kernel.toml (the outlet cup, 1 mm particles, 525 of
them, no bonds, the moment floor 0.1, the pressure bounded by the number density without memory)
run for 2.5 s instead of 6 s (14.3 % of the mass out; the run about 30 s). Measured here: the
density ratio (the bulk density inside over the initial one) over the last third of the run
averages 1.0038 (every sample within 1.5 %), the kernel volume Σ V0 J inside follows the mass
inside within 0.06 %; with the rate J alone (number_density = false) the mean is 1.035 (the
column compacts at unchanged J). The scene's mechanisms reach the term; the refusals name the
key.

Planted faults (benchmarks/planted_faults.py): gravity_kernel_bulk_off (K × 1e-6),
gravity_kernel_neighbours_never_rebuilt, gravity_kernel_moment_floor_dropped and
gravity_kernel_density_memory_dropped; results/planted_faults.md says which test caught each (the
mechanisms' own tests: tests/engine/test_kernel_stress.py)."""

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes import RUNNERS
from tibpm.scenes.loader import SceneError, load_scene

SCENE = "scenes/gravity_flow_outlet_kernel.toml"
SHORT = ["run.duration=2.5", "run.samples=50", "run.snapshots=2", "run.vtk=false"]


@pytest.fixture(scope="module")
def column(taichi, tmp_path_factory):
    scene = load_scene(SCENE, SHORT)
    path = RUNNERS[scene.runner].run(scene, tmp_path_factory.mktemp("kernel_column"),
                                     progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_column_drains_without_bonds(column):
    assert column.attrs["bonds"] == 0 and column.attrs["material"] == "kernel_stress"
    assert column.attrs["status"] == "complete"
    total = float(column.attrs["bulk_density_kg_m3"] * column.attrs["cup_area_m2"]
                  * column.attrs["initial_height_m"])
    out = float(column.outflow_mass[-1]) / total
    assert 0.08 < out < 0.3, out          # measured 14.3 %


def test_density_inside_is_held(column):
    """Mean density ratio over the last third: measured 1.0038 (the rate J alone: 1.035; the
    planted faults: the neighbour list never rebuilt and K × 1e-6, results/planted_faults.md);
    bound 1 % (the samples scatter by about ±1 %), every sample within 3 % (measured 1.5 %)."""
    rho = column.density_ratio.values
    late = rho[2 * len(rho) // 3:]
    assert abs(float(np.mean(late)) - 1.0) < 0.01, late
    assert float(np.max(np.abs(rho - 1.0))) < 0.03, rho


def test_kernel_volume_follows_the_mass_inside(column):
    """Σ V0 J inside over its start against the mass fraction inside: measured within 0.06 %
    (J the bounded J_p = min(J, S⁰/S), the one the volumes and the pressure take); bound
    1 %."""
    total = float(column.attrs["bulk_density_kg_m3"] * column.attrs["cup_area_m2"]
                  * column.attrs["initial_height_m"])
    inside = 1.0 - column.outflow_mass.values / total
    kernel = column.kernel_volume.values / float(column.kernel_volume[0])
    assert np.max(np.abs(kernel / inside - 1.0)) < 0.01


@pytest.mark.parametrize("override, key", [("volumetric.poisson_ratio=0.45", "volumetric"),
                                           ("run.particle_contacts=true",
                                            "particle_contacts"),
                                           ("run.break_strain=0.2", "break_strain"),
                                           ("breakage.strain=0.2", "breakage"),
                                           ('law.moduli="bond"', "law.moduli")])
def test_the_bonded_networks_settings_are_refused(override, key):
    with pytest.raises(SceneError, match=key):
        load_scene(SCENE, [override])


def test_the_bonded_default_is_kept():
    from tibpm.scenes import kernel_material

    scene = load_scene("scenes/gravity_flow_outlet.toml")
    assert scene["run"]["material"] == "bonds" and not kernel_material.given(scene)


def test_the_scenes_mechanisms_reach_the_term(column):
    """The scene's moment floor (0.1) and the pressure-only number-density bound reach the
    term and the record; a bad value is refused naming the key."""
    from tibpm.scenes.gravity_flow import plan_kernel_column

    kernel = plan_kernel_column(load_scene(SCENE)).kernel
    assert kernel.moment_floor == 0.1 and kernel.number_density and not kernel.density_memory
    assert kernel.core == 0.0
    assert column.attrs["kernel_moment_floor"] == 0.1
    assert column.attrs["kernel_density_memory"] == 0
    for bad, key in (("kernel_stress.moment_floor=1.5", "moment_floor"),
                     ("kernel_stress.core=-0.1", "core"),
                     ("kernel_stress.core_stiffness=0", "core_stiffness")):
        with pytest.raises(SceneError, match=key):
            load_scene(SCENE, [bad])


def test_describe_names_the_kernel_and_no_bonds():
    from tibpm.scenes.build import network_summary
    from tibpm.scenes.gravity_flow import describe_terms, plan_kernel_column

    scene = load_scene(SCENE)
    plan = plan_kernel_column(scene)
    assert plan.system.n_bonds == 0
    assert plan.crit == pytest.approx(min(plan.info["walls_time_step_s"],
                                          plan.info["kernel_stable_time_step_s"]))
    assert any(line.startswith("kernel_stress") for line in describe_terms(scene))
    assert network_summary(scene) is None
