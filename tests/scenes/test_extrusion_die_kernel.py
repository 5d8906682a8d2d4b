"""Scene extrusion with the kernel-stress material through a slot die
(scenes/extrusion_die_kernel.toml), small: 432 particles (d = 1 mm, the barrel 12 × 3 × 12 mm,
the side walls the kernel's mirror planes), the plate at 2 mm/s for 1.5 s. Measured here: the
extrudate's volume flow ṁ/ρ₀ over the piston's swept rate A_p v_p over 0.5–1.5 s, and the
barrel's bulk density against ρ₀; the refusals of the bonded network's keys name the key.

Planted (results/extrusion_die.md): the kernel's bulk term off, by hand as K = 1 Pa and as the
register's kernel_bulk_off (benchmarks/planted_faults.py): both tests fail."""

from pathlib import Path

import pytest
import xarray as xr

from tibpm.scenes import RUNNERS
from tibpm.scenes.loader import SceneError, load_scene

SCENE = str(Path(__file__).resolve().parents[2] / "scenes" / "extrusion_die_kernel.toml")
SMALL = ["packing.cells=[12, 3, 12]", "run.compress_time=1.5", "run.balance_window=[0.3333, 1.0]",
         "run.samples=120"]


@pytest.fixture(scope="module")
def die(taichi, tmp_path_factory):
    scene = load_scene(SCENE, SMALL)
    path = RUNNERS[scene.runner].run(scene, tmp_path_factory.mktemp("die"), progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_volume_flow_is_the_swept_rate(die):
    """ṁ/ρ₀ over A_p v_p: measured −0.56 %; bound 2 % (the crossing rows of a 1 mm lattice
    move it by up to 1.2 % with the window: results/extrusion_die.md). Planted, K = 1 Pa:
    −80 % (0.20)."""
    assert float(die.swept_rate_steady) == pytest.approx(12e-3 * 3e-3 * 2e-3, rel=1e-9)
    assert float(die.mass_balance_ratio) == pytest.approx(1.0, abs=0.02)


def test_barrel_density_is_held(die):
    """The barrel's density over its start at the window's end and its mean over the window:
    measured 0.00 % and −0.45 %; bound 1.5 % (one row of the slot leaving is 1.7 % of the
    barrel's mass at the end). Planted, K = 1 Pa: +28 % and +18 %."""
    assert float(die.barrel_density_ratio_end) == pytest.approx(1.0, abs=0.015)
    assert float(die.barrel_density_ratio_mean) == pytest.approx(1.0, abs=0.015)
    assert die.attrs["bonds"] == 0
    assert die.attrs["kernel_mirror_planes"] == "the four side walls"


@pytest.mark.parametrize("override, key", [("run.break_strain=0.1", "break_strain"),
                                           ("volumetric.bulk_modulus=1e6", "volumetric"),
                                           ("run.wall_friction=0.2", "wall_friction"),
                                           ('law.moduli="bond"', "moduli")])
def test_the_bonded_networks_keys_are_refused(override, key):
    with pytest.raises(SceneError, match=key):
        load_scene(SCENE, SMALL + [override])


def test_mirrors_are_refused_with_bonds():
    with pytest.raises(SceneError, match="wall_mirrors"):
        load_scene("extrusion", ["run.wall_mirrors=true"])


def test_describe_names_the_kernel_and_no_bonds():
    from tibpm.scenes.extrusion import describe_terms, plan_kernel_press

    scene = load_scene(SCENE, SMALL)
    plan = plan_kernel_press(scene)
    assert plan.system.n_bonds == 0 and len(plan.kernel.mirrors) == 4
    assert any(line.startswith("kernel_stress") for line in describe_terms(scene))
