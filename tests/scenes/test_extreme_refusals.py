"""Scenes at the edges refused or warned about at load, before any simulation, with messages
that name the cause: a floppy random packing bonded only at contact, a nearly floppy one, and
a stiff law arm under the trapezoidal update over the step budget. Each failed on the code
before these checks (the first two loaded silently, the third loaded and was refused only
after the elastic β run, naming no arm). Then the same network check in every other scene, a
stiff volumetric term in the rheometer's step budget, and the cup scenes' walls (too stiff:
named as setting Δt; too soft: their share of the strain; by default as stiff as the law's
glassy modulus asks)."""

import pytest

from tibpm.scenes.loader import SceneError, load_scene

RANDOM = ["packing.kind=random", "packing.box=[3.0e-3, 3.0e-3, 4.0e-3]",
          "packing.radius=0.3e-3"]


def test_random_packing_bonded_at_contact_is_refused_as_floppy():
    with pytest.raises(SceneError) as exc:
        load_scene("oscillatory_shear", RANDOM + ["packing.solid_fraction=0.4",
                                                  "bonds.lambda=1.0"])
    text = str(exc.value)
    assert "floppy" in text and "rattlers" in text and "coordination" in text
    assert "bonds.lambda" in text and "packing.solid_fraction" in text
    assert "steps per period" not in text


def test_near_isostatic_packing_is_warned_about():
    scene = load_scene("oscillatory_shear", RANDOM + ["packing.solid_fraction=0.5",
                                                      "bonds.lambda=1.01"])
    text = " ".join(scene.warnings)
    assert "nearly floppy" in text and "isostatic" in text


def test_stiff_arm_under_trapezoidal_update_is_refused_naming_it():
    """Material 1 with its fast arm 1000× stiffer: the trapezoidal update needs 427840 steps a
    period at 10 rad/s; the exponential one 6720 (the issue's 20,160 for 3 periods)."""
    with pytest.raises(SceneError) as exc:
        load_scene("oscillatory_shear", ["law.k=[3067, 13890, 3.98e9, 4065.6]",
                                         'law.integrator="trapezoidal"', "run.omega=[10.0]"])
    text = str(exc.value)
    assert "ω = 10 rad/s needs 427840 steps per period" in text
    assert "law arm 3" in text and "trapezoidal" in text
    assert "law.integrator = 'exponential' (6720 steps per period, within the budget)" in text


def test_refusal_exits_2_before_taichi(capsys):
    from tibpm.cli.main import main

    code = main(["scene", "run", "oscillatory_shear", "--out", "unused", *sum(
        (["--set", s] for s in RANDOM + ["packing.solid_fraction=0.4", "bonds.lambda=1.0"]),
        [])])
    assert code == 2
    assert "floppy" in capsys.readouterr().err


RANDOM_FLOPPY = ["packing.kind=random", "packing.radius=0.3e-3", "packing.solid_fraction=0.4",
                 "bonds.lambda=1.0"]


@pytest.mark.parametrize("runner, box", [("extrusion", "[4e-3, 4e-3, 5e-3]"),
                                         ("gravity_flow", "[4e-3, 4e-3, 8e-3]")])
def test_process_scene_refuses_a_floppy_packing_at_load(runner, box):
    """The cup scenes check their network before any work (planted: without the check in
    their ``check`` these loaded silently; measured coordination 3.05 and 2.83 < 4)."""
    with pytest.raises(SceneError) as exc:
        load_scene(runner, RANDOM_FLOPPY + [f"packing.box={box}"])
    text = str(exc.value)
    assert "floppy" in text and "coordination" in text and "below the 4" in text
    assert "bonds.lambda" in text and "packing.solid_fraction" in text


def test_size_convergence_refuses_a_floppy_packing_naming_the_resolution():
    """Planted: without the check the floppy resolutions loaded silently."""
    with pytest.raises(SceneError) as exc:
        load_scene("size_convergence", ["packing.solid_fraction=0.4", "bonds.lambda=1.0"])
    assert "run.particles = 172 is floppy" in str(exc.value)


def test_free_vibration_warns_about_a_floppy_free_body():
    """A free body's floppy modes ring at zero frequency: warned, not refused (planted: no
    check, no warning)."""
    scene = load_scene("free_vibration", RANDOM_FLOPPY + ["packing.box=[2e-3, 2e-3, 2e-3]"])
    assert any("is floppy" in w and "coordination 2.57" in w for w in scene.warnings)


@pytest.mark.parametrize("runner", ["extrusion", "gravity_flow", "free_vibration",
                                    "size_convergence", "oscillatory_shear", "periodic_cell"])
def test_describe_prints_the_network_of_every_scene(runner):
    from tibpm.scenes.build import network_summary

    assert "coordination" in network_summary(load_scene(runner, []))


def test_wall_stiffer_than_the_material_is_named_as_setting_the_time_step():
    """gravity_flow's walls at 1e3 × the law's instantaneous 2.2e4 Pa: their contact limit is
    2.05 × shorter than the bonds' (measured); the note names run.wall_modulus and the
    modulus below which the bonds set Δt (planted: no check_walls, no note)."""
    scene = load_scene("gravity_flow", ["run.wall_modulus=2.2e7"])
    text = " ".join(scene.notes)
    assert "run.wall_modulus = 2.2e+07 Pa (1e+03 ×" in text and "sets Δt" in text
    assert "2.05 × shorter than the bonds'" in text and "run.wall_modulus ≤ 5.24e+06 Pa" in text
    assert not scene.warnings


def test_the_packaged_gravity_flow_walls_are_a_note_not_a_warning(capsys):
    """The default 1e8 Pa walls set Δt (4.37 × shorter than the bonds'), a cost in steps, not
    in accuracy: the packaged fluid column at 1e8 and at 5e6 Pa walls (the bonds' Δt) gives
    the same flow rate 0.443607162653 1/s and axial viscosity 115.789473684 Pa·s (measured,
    44482 against 10180 steps), so ``scene describe`` prints it as a note and warns of
    nothing (before: a warning)."""
    from tibpm.cli.main import main

    scene = load_scene("gravity_flow", [])
    assert scene.warnings == [] and len(scene.notes) == 2
    assert scene.notes[0].startswith("the walls' E = 1e+08 Pa, derived (run.wall_modulus = 0)")
    assert "4.37 × shorter than the bonds'" in scene.notes[1]
    assert main(["scene", "describe", "gravity_flow"]) == 0
    out = capsys.readouterr().out
    assert "# note: the derived walls' E (run.wall_modulus = 0) = 1e+08 Pa" in out
    assert "# warning:" not in out


@pytest.mark.parametrize("runner, modulus, share", [
    ("extrusion", "4.0e3", "take 76.7% of the plate's travel"),
    ("gravity_flow", "22.0", "takes 72.5% of the strain")])
def test_wall_softer_than_the_material_is_warned_with_its_share_of_the_strain(
        runner, modulus, share):
    """Walls 1e3 × softer than the law's instantaneous modulus take most of the strain at the
    expected load (the plate's travel through the walls' Hertz overlaps; the column's weight,
    the overlap against the sample's squeeze), and the warning names the E that would do
    (planted: no check_walls, no warning)."""
    scene = load_scene(runner, [f"run.wall_modulus={modulus}"])
    (warned,) = [w for w in scene.warnings if "raise run.wall_modulus" in w]
    assert share in warned and "for under 0.5%" in warned, warned
    assert not any("raise run.wall_modulus" in w for w in load_scene(runner, []).warnings)


def test_stiff_volumetric_term_is_refused_at_load_naming_it():
    """A nodal term of K = 1e11 Pa in the rheometer: bonds and term need 554496 steps a period
    at 10 rad/s (measured), the bonds alone 83.3 × fewer; refused at load, before the β run
    (planted: the term left out of the budget, the scene loaded and failed only in the run)."""
    with pytest.raises(SceneError) as exc:
        load_scene("oscillatory_shear", ['volumetric.kind="nodal"', "volumetric.bulk_modulus=1e11",
                                         "run.omega=[10.0]"])
    text = str(exc.value)
    assert "ω = 10 rad/s needs 554496 steps per period" in text
    assert "the [volumetric] term (nodal, K = 1e+11 Pa) sets Δt" in text
    assert "lower volumetric.bulk_modulus" in text


def test_thin_lattice_column_in_the_cup_is_warned_not_refused():
    """A 2 × 2 cubic column (coordination 3.8 < 4, the walls hold it) loads with a warning
    (planted: lattices refused like random packings, and the process tests' columns failed)."""
    scene = load_scene("gravity_flow", ["packing.cells=[2,2,10]"])
    assert any("coordination 3.8" in w and "a lattice" in w for w in scene.warnings)


def test_walls_taking_over_half_a_percent_are_warned_on_the_terminal_and_in_the_record(
        taichi, tmp_path):
    """The packaged 1e8 Pa walls under a law with a slow stiff arm (k = 1e6 Pa, τ = 0.01 s:
    the walls 97 × its instantaneous modulus): the plate stress through the walls' overlaps
    lags the prediction by an estimated 2.26 % of the largest stress, at sample 30 of 200
    (measured in the run: 2.78 % at sample 26), above the 0.5 % warned about (the estimate
    from the share of the strain at the end of the compression, before: 0.7 %); a run's
    record keeps the warnings its load gave (before: none)."""
    import json

    import xarray as xr

    from tibpm.scenes import RUNNERS

    law = ["law.k=[3067.0, 13890.0, 1.0e6, 4065.6]", "law.mu=[3711.0, 108.7, 1.0e4, 373.4]"]
    (warned,) = [w for w in load_scene("extrusion", law).warnings if "run.wall_modulus" in w]
    assert "by about 2.26% of the largest expected stress" in warned, warned
    assert "of sample 30 of 200" in warned, warned
    small = ["packing.cells=[2,2,4]", "run.compress_time=0.002", "run.hold_time=0.0",
             "run.samples=8", "run.snapshots=2", "run.vtk=false", "run.wall_modulus=1e5"]
    scene = load_scene("extrusion", small)
    assert any("raise run.wall_modulus" in w for w in scene.warnings)
    path = RUNNERS["extrusion"].run(scene, tmp_path, progress=False)
    with xr.open_dataset(path) as ds:
        assert json.loads(ds.attrs["warnings"]) == scene.warnings


#: an EPDM-like law: a glassy arm, k_e + Σk = 1e8 Pa, relaxed within 0.1 ms
GLASSY_LAW = ["law.k=[9.9e7, 9.5e5]", "law.mu=[990.0, 95.0]", "law.k_e=5.0e4"]


def test_default_walls_follow_the_laws_glassy_modulus(taichi, tmp_path):
    """run.wall_modulus = 0 (the packaged default): walls of max(1e8 Pa, 20 × the glassy
    modulus), 2e9 Pa for a glassy modulus of 1e8 Pa, noted and recorded as derived. Run
    (2 × 2 × 4 cubic, 1.07 % strain in 2 ms, compression only, 3296 steps at both moduli:
    the bonds set Δt), the plate stress at the end of compression is 0.28 % under
    M × Boltzmann(G_law) of the imposed strain (measured; 2.1 % at 1e8 Pa walls). At the
    first sample (0.25 ms) the glassy stress builds on overlaps that are still steep in the
    load, and the walls are warned about: 0.86 % estimated (measured 1.2 % of the largest
    stress), 37.7 % at 1e8 Pa (measured 45.1 %), both naming 4.9e9 Pa (planted: the default
    a fixed 1e8 Pa)."""
    import xarray as xr

    from tibpm.scenes import RUNNERS

    short = ["packing.cells=[2,2,4]", "run.compress_time=0.002", "run.hold_time=0.0",
             "run.samples=8", "run.snapshots=2", "run.vtk=false"]
    soft = load_scene("extrusion", short + GLASSY_LAW + ["run.wall_modulus=1e8"])
    (warned,) = [w for w in soft.warnings if "raise run.wall_modulus" in w]
    assert "by about 37.66% of the largest" in warned and "about 4.9e+09 Pa" in warned, warned
    scene = load_scene("extrusion", short + GLASSY_LAW)
    (warned,) = [w for w in scene.warnings if "raise run.wall_modulus" in w]
    assert "by about 0.86% of the largest" in warned and "about 4.9e+09 Pa" in warned, warned
    assert any(n.startswith("the walls' E = 2e+09 Pa, derived") for n in scene.notes)
    with xr.open_dataset(RUNNERS["extrusion"].run(scene, tmp_path, progress=False)) as ds:
        assert ds.attrs["wall_modulus_Pa"] == 2.0e9
        assert ds.attrs["wall_modulus_source"].startswith("derived (run.wall_modulus = 0)")
        err = float(ds.stress.values[-1] / ds.stress_predicted.values[-1] - 1)
    assert abs(err) < 0.006, err
