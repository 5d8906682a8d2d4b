"""Scene ``periodic_cell`` with the volumetric term: a random packing reaches each
target Poisson ratio (0.1, 0.3, 0.45, 0.49) within 0.01 in the dynamic deforming cell, with the
shear modulus within 1 % of its target (the static homogenisation's, from which K/k was solved)
and the confined (oedometric) modulus σ_zz/ε_zz = K + 4G/3 within 1 %;
the cubic lattice with K = 2k gives ν = K/(k + 2K) = 0.4 within 0.005; a target ν in the
oscillatory mode is refused by name."""

import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import periodic_cell as pc

RANDOM = ["packing.kind=random", "packing.box=[3.0e-3, 3.0e-3, 3.0e-3]",
          "packing.solid_fraction=0.55", "packing.radius=0.3e-3", "packing.radius_std=0.05e-3",
          "packing.seed=5", "bonds.lambda=1.15", "bonds.alpha=1.0", "bonds.moments=true"]


def _run(tmp_path, overrides):
    path = pc.run(load_scene("periodic_cell", overrides), tmp_path, progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


@pytest.mark.parametrize("nu", [0.1, 0.3, 0.45, 0.49])
def test_random_packing_reaches_the_target_poisson_ratio(taichi, tmp_path, nu):
    ds = _run(tmp_path, RANDOM + [f"volumetric.poisson_ratio={nu}"])
    assert ds.attrs["status"] == "complete"
    assert abs(float(ds.poisson_ratio) - nu) < 0.01, float(ds.poisson_ratio)
    assert abs(float(ds.shear_factor) / float(ds.shear_factor_oracle) - 1) < 2e-4  # 4.2e-5
    assert float(ds.poisson_ratio_target) == nu and float(ds.volumetric_bulk_modulus) > 0
    # confined (oedometric) compression: σ_zz/ε_zz = K + 4G/3 of the same material
    oedometric = float(ds.bulk_factor) + 4.0 / 3.0 * float(ds.shear_factor)
    assert abs(float(ds.uniaxial_strain_factor) / oedometric - 1) < 0.01


def test_cubic_lattice_with_the_term(taichi, tmp_path):
    ds = _run(tmp_path, ["packing.cells=[3, 3, 3]", "volumetric.bulk_modulus=2.0e6"])
    # measured 6.7e-16 and 1.7e-13: bounds at the floor of a dynamic run
    assert abs(float(ds.poisson_ratio) - 0.4) < 1e-9
    assert abs(float(ds.uniaxial_strain_factor) - 3.0) < 3 * 1e-9


def test_a_target_poisson_ratio_needs_the_static_mode():
    with pytest.raises(SceneError, match="volumetric.poisson_ratio"):
        load_scene("periodic_cell", ["run.mode=oscillatory", "volumetric.poisson_ratio=0.3"])


STIFF_TERM = ["packing.cells=[3, 3, 3]", 'volumetric.kind="nodal"']


def test_a_stiff_volumetric_term_is_refused_at_load_naming_it(monkeypatch):
    """Static mode, a nodal term of K = 1e13 Pa beside the 1 MPa reference bond: the bonds and
    the term need 390912 steps a period (measured), the bonds alone 820 × fewer; refused at
    load, before any Taichi field (planted: the term left out of the load check, the scene
    loaded and was refused only inside the first mode's run)."""
    def no_run(*a, **k):
        raise AssertionError("a cell was built")

    monkeypatch.setattr(pc, "CellRun", no_run)
    with pytest.raises(SceneError) as exc:
        load_scene("periodic_cell", STIFF_TERM + ["volumetric.bulk_modulus=1e13"])
    text = str(exc.value)
    assert "run.static_omega = 1 rad/s (the static modes) needs 390912 steps per period" in text
    assert "the [volumetric] term (nodal, K = 1e+13 Pa) sets Δt" in text
    assert "lower volumetric.bulk_modulus" in text and "quasi_static_ratio to 15.3" in text


@pytest.mark.parametrize("mode", ["static", "oscillatory"])
def test_the_load_check_takes_the_step_the_run_takes(taichi, mode):
    """K = 1e11 Pa: the load check's steps a period N is the run's own (Simulation's term
    limit, CellRun.measure): refused at load with a budget of N − 1, and with N the run's
    first mode takes N steps a period."""
    keys = STIFF_TERM + ["volumetric.bulk_modulus=1e11", f"run.mode={mode}",
                         "run.omega=[10.0]"]
    with pytest.raises(SceneError) as exc:
        load_scene("periodic_cell", keys + ["run.max_steps_per_period=100"])
    steps = int(str(exc.value).split(" needs ")[1].split(" steps")[0])
    assert "[volumetric] term" in str(exc.value)
    assert "quasi_static_ratio to" not in str(exc.value)   # below 1 there: not advised
    with pytest.raises(SceneError, match=f"needs {steps} steps per period"):
        load_scene("periodic_cell", keys + [f"run.max_steps_per_period={steps - 1}"])
    scene = load_scene("periodic_cell", keys + [f"run.max_steps_per_period={steps}"])
    system = pc.build_cell_system(scene)
    term, _ = pc.common.volumetric_term(scene, system, pc.K_REF, pc.common.bond_flags(scene))
    law = pc.scene_law(scene)
    cell = pc.CellRun(scene, system, law, term)
    cell.sim.run = lambda *a, **k: None     # the step is chosen; nothing is run
    omega = scene["run"]["static_omega"] if mode == "static" else 10.0
    modulus = pc.K_REF if mode == "static" else abs(law.complex_modulus(omega))
    res = cell.measure("simple_shear", omega, modulus)
    assert round(2 * 3.141592653589793 / omega / res["time_step"]) == steps


def test_a_bulk_law_in_the_static_modes_is_refused_naming_the_mode():
    """A Maxwell bulk law in the static modes (elastic reference bond, one K in the oracle):
    the run measured a bulk factor of 0.333 against its oracle's 0.433 and said nothing
    (before: loaded); refused, naming the mode; the oscillatory mode takes it."""
    law = ['volumetric.kind="nodal"', 'volumetric_law.name="maxwell"', "volumetric_law.k=[1e6]",
           "volumetric_law.mu=[1e3]", "volumetric_law.k_e=1e5"]
    with pytest.raises(SceneError, match='with run.mode = "static": the static factors are '
                                         'elastic'):
        load_scene("periodic_cell", ["packing.cells=[3, 3, 3]"] + law)
    load_scene("periodic_cell", ["packing.cells=[3, 3, 3]", "run.mode=oscillatory",
                                 "run.omega=[10.0]"] + law)
