"""The process scenes against their exact linear-viscoelastic predictions, on tiny
samples: the extrusion plate's stress over compression and the first part of the hold, the
column's settlement under its own weight (elastic: ρ g H₀²/(2M); a Maxwell fluid: the creep
ρ g H₀²/2 J(t)/M), and the VTK files of the snapshots opened with meshio."""

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import RUNNERS

SMALL_EXTRUSION = ["packing.cells=[2,2,6]", "packing.radius=0.5e-3", "run.compress_time=0.005",
                   "run.hold_time=0.02", "run.hold_mass_scaling=1.0", "run.samples=25",
                   "run.wall_modulus=1e9"]


def run_scene(name, overrides, out):
    scene = load_scene(name, overrides)
    return xr.open_dataset(RUNNERS[scene.runner].run(scene, out, progress=False))


@pytest.fixture(scope="module")
def extrusion(taichi, tmp_path_factory):
    out = tmp_path_factory.mktemp("extrusion")
    return run_scene("extrusion", SMALL_EXTRUSION, out), out


def test_extrusion_plate_stress_follows_the_exact_prediction(extrusion):
    """Material 1, 2×2×6 cubic column, 1.2 % strain in 5 ms then 20 ms held (real density):
    the plate stress follows M × Boltzmann(G_law) of the imposed history within 2 % from
    t_c/4 on (the first samples carry the Hertz contacts' start from zero overlap), and that
    of the measured layer strain within 2 % from the second sample on (before it, the strain
    bends as the contacts load, which its straight-line interpolation misses); compression and
    relaxation viscosities within 2 % of their exact values."""
    ds, _ = extrusion
    t, sigma = ds.time.values, ds.stress.values
    t_c = 0.005
    late = t >= t_c / 4
    err = np.abs(sigma[late] / ds.stress_predicted.values[late] - 1)
    assert err.max() < 0.02, err.max()
    err_sample = np.abs(sigma[2:] / ds.stress_predicted_sample.values[2:] - 1)
    assert err_sample.max() < 0.02, err_sample.max()
    assert set(np.unique(ds.phase.values)) == {0, 1}
    assert int(ds.extruded_particles.max()) == 0        # the closed cup keeps them in
    for key in ("compression_viscosity", "relaxation_viscosity"):
        assert abs(float(ds[key]) / float(ds[key + "_exact"]) - 1) < 0.02, key
    assert float(ds.heuristic_relaxation_viscosity) == pytest.approx(4256.2, rel=1e-12)
    assert ds.attrs["particles"] == 24


def test_extrusion_vtk_files_hold_the_named_arrays(extrusion):
    """Each snapshot wrote a particle file (radius, velocity, displacement) and a bond file
    (normal_force, force, broken) that meshio reads back; at the end of compression every bond
    along z is in compression (normal force < 0)."""
    import meshio

    from tibpm.io.vtk import BOND_ARRAYS, PARTICLE_ARRAYS

    ds, out = extrusion
    files = sorted((out / "extrusion_vtk").glob("*.vtu"))
    assert len(files) == 2 * len(ds.snapshot_time)
    for path in files:
        mesh = meshio.read(path)
        assert mesh.points.shape == (24, 3)
        if "_particles_" in path.name:
            assert set(PARTICLE_ARRAYS) <= set(mesh.point_data)
            assert np.allclose(mesh.point_data["radius"], 0.5e-3, rtol=1e-12, atol=0)
        else:
            assert set(BOND_ARRAYS) <= set(mesh.cell_data)
    k = int(np.argmin(abs(ds.snapshot_time.values - 0.005)))
    bonds = meshio.read(out / "extrusion_vtk" / f"extrusion_bonds_{k:03d}.vtu")
    lines = bonds.cells_dict["line"]
    along_z = np.abs(bonds.points[lines[:, 1], 2] - bonds.points[lines[:, 0], 2]) > 0.5e-3
    assert np.all(bonds.cell_data["normal_force"][0][along_z] < 0)


def test_extrusion_writes_run_snapshots_snapshots_one_at_the_end_of_compression(extrusion):
    ds, _ = extrusion
    t = ds.snapshot_time.values
    assert len(t) == 4                                  # the scene's run.snapshots
    assert t[0] == 0.0 and np.isclose(t, 0.005, rtol=1e-6).any()


def test_gravity_flow_writes_run_snapshots_snapshots(taichi, tmp_path):
    ds = run_scene("gravity_flow", ["packing.cells=[2,2,3]", "run.duration=0.005",
                                    "run.samples=8", "run.snapshots=4", "run.vtk=false"],
                   tmp_path)
    t = ds.snapshot_time.values
    assert len(t) == 4 and t[0] == 0.0


def _progress_fractions(text):
    """The percentages of the progress lines in ``text``, in order."""
    return [float(line[1:line.index("%")]) for line in text.splitlines()
            if line.startswith("[") and "%]" in line]


@pytest.mark.parametrize("name, overrides", [
    ("extrusion", SMALL_EXTRUSION),
    ("gravity_flow", ["packing.cells=[2,2,3]", "run.duration=0.01", "run.samples=20",
                      "run.vtk=false"])])
def test_process_scene_progress_moves_with_the_steps_and_says_a_finite_time_left(
        taichi, tmp_path, capsys, name, overrides):
    scene = load_scene(name, overrides)
    RUNNERS[scene.runner].run(scene, tmp_path, progress=True)
    err = capsys.readouterr().err
    fractions = _progress_fractions(err)
    assert len({f for f in fractions if 0 < f < 100}) >= 3, err
    assert fractions == sorted(fractions) and fractions[-1] == 100.0
    assert "nan" not in err


def test_elastic_column_settles_by_rho_g_h2_over_2m(taichi, tmp_path):
    """A 1×1×100 elastic column (k = 1e5 Pa, cubic: M = k) in a frictionless cup, local
    damping 0.7: after 0.3 s it rests at ρ g H₀²/(2M) within 2 % (the lattice's exact
    (N − 1)/N of it within 0.2 %)."""
    ds = run_scene("gravity_flow", ["packing.cells=[1,1,100]", "law.name=elastic", "law.k=1e5",
                                    "run.local_damping=0.7", "run.duration=0.3",
                                    "run.samples=20", "run.vtk=false"], tmp_path)
    u = float(ds.settlement.values[-1])
    assert abs(u / ds.attrs["elastic_settlement_m"] - 1) < 0.02
    assert abs(u / float(ds.settlement_predicted_layers.values[-1]) - 1) < 0.002


def test_fluid_column_creeps_as_predicted(taichi, tmp_path):
    """The default Maxwell fluid (η₀ = 110 Pa·s), a 2×2×10 column: the settlement follows the
    layered exact creep ρ g H₀²/2 J(t)/M × (N − 1)/N within 0.5 % after 0.02 s (measured
    0.13 %; the transient of gravity switched on), and the window's flow rate within 5e-5
    (measured 1.2e-5)."""
    ds = run_scene("gravity_flow", ["packing.cells=[2,2,10]", "run.duration=0.2",
                                    "run.samples=20", "run.vtk=false"], tmp_path)
    keep = ds.time.values >= 0.02
    ratio = ds.settlement.values[keep] / ds.settlement_predicted_layers.values[keep]
    assert np.abs(ratio - 1).max() < 0.005
    assert abs(float(ds.flow_rate) / (0.9 * float(ds.flow_rate_exact)) - 1) < 5e-5


def test_bad_plate_travel_is_named():
    with pytest.raises(SceneError, match="run.plate_speed × run.compress_time"):
        load_scene("extrusion", ["run.compress_time=1.0"])


def test_extrusion_takes_a_burgers_law_file(taichi, tmp_path):
    """Any calibrated parameter file by law.file: the seed's Burgers set for 11.5–34.1 rad/s
    (its exact prediction through the equal two Maxwell arms) on the same tiny cup, within 2 %
    from t_c/4 on. At density 1 kg/m³: this law has no fast viscous arm to damp the wave the
    plate's velocity step starts (ρ c v ≈ 50 Pa against σ ≈ 400 Pa at 1000 kg/m³, 30 %
    ringing measured; 2.6 % at 10 kg/m³), so the sample is made light to be quasi-static."""
    from tibpm.io.paramfile import write_params

    write_params(tmp_path / "burgers.toml", "burgers",
                 {"k_m": 3.22e4, "mu_m": 0.85e4, "k_k": 2.14e4, "mu_k": 658.1})
    ds = run_scene("extrusion", SMALL_EXTRUSION + [f"law.file={tmp_path / 'burgers.toml'}",
                                                   "run.vtk=false", "material.density=1.0"],
                   tmp_path)
    assert ds.attrs["law"] == "burgers"
    late = ds.time.values >= 0.005 / 4
    err = np.abs(ds.stress.values[late] / ds.stress_predicted.values[late] - 1)
    assert err.max() < 0.02, err.max()


def test_user_scene_extrusion_random_validates():
    scene = load_scene("extrusion_random")
    assert scene.runner == "extrusion" and scene["packing"]["kind"] == "random"


def test_extrusion_outlet_lets_material_out(taichi, tmp_path):
    """With a 2.2 mm slot in the bottom of a 6 × 3 × 6 cup (1 mm particles), a 2.4 mm stroke
    pushes the two particle columns above the slot out (6 bottom particles below the bottom by
    the end; the closed cup keeps every particle in: the plate-stress test)."""
    ds = run_scene("extrusion", ["packing.cells=[6,3,6]", "packing.radius=0.5e-3",
                                 "run.orifice=2.2e-3", "run.compress_time=0.2",
                                 "run.hold_time=0.0", "run.vtk=false", "run.samples=10"],
                   tmp_path)
    assert int(ds.extruded_particles[-1]) == 6
    assert "slot" in ds.attrs["outlet"]


def test_extrusion_with_volumetric_term_follows_the_exact_prediction(taichi, tmp_path):
    """The same tiny cup with a nodal-volume term for ν = 0.45 (K = r |G*(2π v/h_mat)|, r from
    the periodic lattice's static homogenisation): every point is in affine uniaxial strain, so
    the term adds K_c = K × (hull of the centres' cross-section)/(cup's) = K/4 here (1 mm of
    centres in a 2 mm cup) to M G_law(t); the plate stress follows M Boltzmann(G_law) + K_c ε
    within 2 % from t_c/4 on (measured 0.5 %: the side walls' Hertz compliance lets the
    sample widen a little under the term's lateral push; 3.7 % at the default-like 1e9 Pa walls
    with K = 1e5 Pa, hence 1e10 Pa here). Planted: K_c left out of the prediction, the test
    fails (measured 2.05 × the prediction)."""
    ds = run_scene("extrusion", SMALL_EXTRUSION + ["run.wall_modulus=1e10", "run.vtk=false",
                                                   "volumetric.poisson_ratio=0.45"], tmp_path)
    k = float(ds.attrs["volumetric_bulk_modulus"])
    assert ds.attrs["volumetric_kind"] == "nodal"
    assert float(ds.attrs["volumetric_confined_modulus_Pa"]) == pytest.approx(k / 4, rel=1e-9)
    late = ds.time.values >= 0.005 / 4
    err = np.abs(ds.stress.values[late] / ds.stress_predicted.values[late] - 1)
    assert err.max() < 0.02, err.max()
    # the term carries most of the plate stress at the end of the hold (not a small addition)
    strain = ds.strain.values[-1]
    assert k / 4 * strain > 0.5 * ds.stress_predicted.values[-1]


def test_fluid_column_with_elastic_bulk_term_creeps_to_a_bound(taichi, tmp_path):
    """The default Maxwell fluid (k_e = 0) with a nodal-volume term K = 4000 Pa on a 2×2×10
    column (K_c = K/4 = 1000 Pa), 1e10 Pa walls: the exact creep of M G_law(t) + K_c (a fluid
    arm in parallel with a spring: bounded, settling to ρ g H₀²/(2 K_c) with retardation
    times from the arms' spectrum), × (N − 1)/N for the layered column, holds within 2 % after
    0.02 s (measured 0.3 %; 2.8 % with the default 1e8 Pa walls, the sample widening under the
    term's lateral push); the column stops flowing: its last-tenth settlement rate is under
    5 % of the first tenth's, and it ends within 3 % below the equilibrium (N − 1)/N ρ g
    H₀²/(2 K_c). Planted: the term left out of the run, the test fails (ratio 1.35 to 3.9)."""
    ds = run_scene("gravity_flow", ["packing.cells=[2,2,10]", "run.duration=0.5",
                                    "run.samples=20", "run.vtk=false", "run.wall_modulus=1e10",
                                    "volumetric.bulk_modulus=4000"], tmp_path)
    assert float(ds.attrs["volumetric_confined_modulus_Pa"]) == pytest.approx(1000.0, rel=1e-9)
    t, u = ds.time.values, ds.settlement.values
    keep = t >= 0.02
    ratio = u[keep] / ds.settlement_predicted_layers.values[keep]
    assert np.abs(ratio - 1).max() < 0.02, ratio
    rate_first = (u[2] - u[0]) / (t[2] - t[0])
    rate_last = (u[-1] - u[-3]) / (t[-1] - t[-3])
    assert rate_last < 0.05 * rate_first
    bound = 0.9 * float(ds.attrs["elastic_settlement_m"])
    assert 0.97 * bound < u[-1] < bound


def test_extrusion_plate_lifts_off_and_never_pulls(taichi, tmp_path):
    """The tiny cup compressed 5 ms, then the plate retracts at the compression speed for
    20 ms: material 1 springs back more slowly than the plate leaves (its slow arms hold the
    strain), so the exact prediction of the imposed history turns to tension (−0.5 × its
    peak); the plate, a wall that only pushes, reads ≥ 0 at every sample (round-off: exactly 0
    once the contact opens), phase 2 ("lifted off") appears only after the predicted stress
    has crossed zero and stays to the end, and before the crossing the measured stress
    follows the prediction within 2 % (from t_c/4 to 80 % of the peak on the way down).
    Planted: the phase flag set only below −1 N (a plate that must pull to count as lifted)
    fails the phase-2 assertion."""
    ds = run_scene("extrusion", SMALL_EXTRUSION + ["run.retract_speed=0.012", "run.vtk=false"],
                   tmp_path)
    t, force, pred = ds.time.values, ds.plate_force.values, ds.stress_predicted.values
    phase = ds.phase.values
    assert force.min() >= 0.0
    assert pred.min() < -0.3 * pred.max()             # the imposed history would pull
    assert 2 in phase and np.all(phase[np.argmax(phase == 2):] == 2)
    first_lift = t[np.argmax(phase == 2)]
    crossing = t[np.argmax((t > 0.005) & (pred <= 0))]
    assert first_lift >= crossing - 1e-12
    assert np.all(force[phase == 2] == 0.0)
    i_peak = int(np.argmax(pred))
    contact = (t >= 0.005 / 4) & ((np.arange(len(t)) <= i_peak) | (pred >= 0.8 * pred.max()))
    err = np.abs(ds.stress.values[contact] / pred[contact] - 1)
    assert err.max() < 0.02, err.max()


def test_gravity_flow_friction_gives_wall_shear(taichi, tmp_path):
    """The source's μ′_sim = τ_walls/ε̇ (scenes/gravity_flow_friction.toml, a small random
    column): with wall friction 0.3 the random packing (ν > 0) presses on the side walls and
    they take shear, τ_walls > 0 and μ′_sim > 0 is recorded beside μ′(2π ε̇) and η₀; with
    frictionless walls τ_walls is exactly 0 at every sample. Planted: the walls built without
    their tangential part whatever the friction, the friction run fails (τ = 0)."""
    small = ["packing.box=[3e-3,3e-3,8e-3]", "run.duration=0.05", "run.samples=10",
             "run.vtk=false"]
    ds = run_scene("gravity_flow_friction", small, tmp_path / "friction")
    assert ds.attrs["particles"] > 20
    assert float(ds.wall_shear_stress_mean) > 0
    assert float(ds.viscosity_walls) > 0
    assert float(ds.heuristic_viscosity) > 0
    assert float(ds.zero_shear_viscosity) == pytest.approx(110.0, rel=1e-12)
    free = run_scene("gravity_flow_friction", small + ["run.wall_friction=0.0"],
                     tmp_path / "free")
    assert np.all(free.wall_shear_stress.values == 0.0)
    assert float(free.viscosity_walls) == 0.0


def test_gravity_flow_outlet_drains_and_the_closed_cup_keeps_everything(taichi, tmp_path):
    """A 6 × 2 × 10 cubic column of the default Maxwell fluid (1 mm particles, H₀ = 20 mm,
    12 mm wide) over a 4 mm slot (the two particle columns above it), masses × 100, 0.5 s:
    material leaves through the outlet (particles below the bottom, their mass = count × the
    particle mass, H₀ × the mass fraction inside = height_volume to 1e-12) and the column's
    height H falls; with orifice 0 (the closed cup) nothing leaves at any sample and
    height_volume stays H₀. Planted: the runner building the cup without the slot (orifice
    not passed to cup_walls), the outlet run fails (0 particles out)."""
    small = ["packing.cells=[6,2,10]", "packing.radius=1e-3", "run.duration=0.5",
             "run.mass_scaling=100", "run.samples=20", "run.vtk=false"]
    ds = run_scene("gravity_flow", small + ["run.orifice=4e-3"], tmp_path / "outlet")
    out = ds.outflow_particles.values
    m = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
              * ds.attrs["initial_height_m"]) / ds.attrs["particles"]   # kg per particle
    h0 = ds.attrs["initial_height_m"]
    assert out[0] == 0 and out[-1] >= 4, out
    assert np.all(np.diff(out) >= 0)
    assert np.allclose(ds.outflow_mass.values, out * m, rtol=1e-12, atol=0)
    assert np.allclose(ds.height_volume.values, h0 * (1 - out / ds.attrs["particles"]),
                       rtol=1e-12, atol=0)
    assert float(ds.height[-1]) < float(ds.height[0]) - 2e-3
    assert float(ds.flow_rate_volume) > 0 and float(ds.outflow_rate) > 0
    assert "slot" in ds.attrs["outlet"]
    closed = run_scene("gravity_flow", small, tmp_path / "closed")
    assert np.all(closed.outflow_particles.values == 0)
    assert np.all(closed.height_volume.values == h0)
    assert float(closed.flow_rate_volume) == 0.0
    assert "outlet" not in closed.attrs


def test_user_scene_gravity_flow_outlet_validates():
    scene = load_scene("gravity_flow_outlet")
    assert scene.runner == "gravity_flow" and scene["run"]["orifice"] > 0
    assert scene["volumetric"]["kind"] == "bonds"


def test_gravity_flow_outlet_force_balance_closes(taichi, tmp_path):
    """The outlet scene's cup at 10 × 5 × 12 mm (79 random particles, a 4 mm slot, friction
    0.1, the bond-based term ν = 0.45), 0.5 s: once the start-up transient is over (t ≥
    0.25 s, quasi-static) the side walls, the two bottom strips and the catch floor carry the
    weight, (side + bottom + floor)/W = 1 within 1 % (measured 0.3 %); the side walls carry a
    real share (friction, > 10 %), all of it upward, so τ_walls × perimeter × H equals their
    signed force to 1e-9. Planted: the bottom's force read from its first strip only, the
    balance fails (the left strip's share missing)."""
    ds = run_scene("gravity_flow_outlet", ["packing.box=[10e-3,5e-3,12e-3]",
                                           "run.orifice=4e-3", "run.duration=0.5",
                                           "run.samples=20", "run.vtk=false"], tmp_path)
    weight = 9.81 * float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                          * ds.attrs["initial_height_m"])
    late = ds.time.values >= 0.25
    carried = (ds.side_force_z.values + ds.bottom_force.values + ds.floor_force.values)[late]
    assert np.abs(carried / weight - 1).max() < 0.01, carried / weight
    side = ds.side_force_z.values[late]
    assert side.min() > 0.1 * weight
    shear = (ds.wall_shear_stress.values * ds.attrs["cup_perimeter_m"] * ds.height.values)[late]
    np.testing.assert_allclose(shear, side, rtol=1e-9)
