"""The elastic bond and what it stands on: packings and their bonds, one bond under Verlet (period,
energy), bond forces at rest and under rigid motion, the bond-frame histories, the stable-step
check of a scene, the scene file errors and the CLI that reads them."""

import math

import numpy as np
import pytest

from tibpm.laws import make_law
from tibpm.sample.bonding import brute_force_bonds, find_bonds
from tibpm.sample.packing import cubic_lattice, random_packing
from tibpm.sample.system import build_system
from tibpm.mechanics.stable_dt import critical_time_step

from factories import two_bonded_particles

R = 0.5e-3
RHO = 1000.0
K = 1.0e6


# ----------------------------------------------------------------------------- packings
def test_cubic_lattice_interior_coordination_is_six():
    x, r, box = cubic_lattice((6, 6, 6), R)
    system = build_system(x, r, RHO, 1.05, box)
    idx = np.arange(len(x)).reshape(6, 6, 6)
    interior = idx[1:-1, 1:-1, 1:-1].ravel()
    assert np.all(system.coordination()[interior] == 6)
    assert system.n_bonds == 3 * 36 * 5


@pytest.mark.parametrize("periodic", [(False, False, False), (True, True, False)])
def test_cell_list_bonds_equal_brute_force_on_random_packing(periodic):
    size = np.array([0.008, 0.008, 0.006])
    x, r, _ = random_packing(size, 0.5, 0.3e-3, 0.05e-3, seed=3, periodic=periodic)
    assert len(x) > 500
    a = find_bonds(x, r, 1.1, size, periodic)
    b = brute_force_bonds(x, r, 1.1, size, periodic)
    assert len(a[0]) > len(x)  # a connected packing, not an empty comparison
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2], b[2])


def test_random_packing_is_reproducible_and_hits_solid_fraction():
    size = [0.006] * 3
    x1, r1, _ = random_packing(size, 0.45, 0.3e-3, 0.03e-3, seed=7)
    x2, r2, _ = random_packing(size, 0.45, 0.3e-3, 0.03e-3, seed=7)
    np.testing.assert_array_equal(x1, x2)
    phi = np.sum(4 / 3 * np.pi * r1 ** 3) / np.prod(size)
    assert abs(phi - 0.45) < 1e-9


# ----------------------------------------------------------------------------- one bond
def test_two_particle_period_matches_analytic(taichi):
    """Δt = T/1000: Verlet's period error is (ωΔt)²/24 ≈ 2e-6, far below the 1e-4 asked."""
    from tibpm.engine import Simulation

    system = two_bonded_particles(R, RHO)
    law = make_law("elastic", {"k": K})
    y = K * np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    omega = math.sqrt(y * (1 / system.mass[0] + 1 / system.mass[1]))
    period = 2 * math.pi / omega
    dt = period / 1000
    sim = Simulation(system, law, dt, tangential=False)
    x0 = system.position.copy()
    x0[1, 0] += 0.01 * 2 * R
    sim.x.from_numpy(x0)
    ext = []
    for _ in range(5200):
        sim.step(1)
        pos = sim.x.to_numpy()
        ext.append(pos[1, 0] - pos[0, 0] - 2 * R)
    ext = np.array(ext)
    t = dt * np.arange(1, len(ext) + 1)
    up = np.nonzero((ext[:-1] < 0) & (ext[1:] >= 0))[0]
    crossings = t[up] - ext[up] * dt / (ext[up + 1] - ext[up])
    measured = np.mean(np.diff(crossings))
    assert len(crossings) >= 4
    assert abs(measured / period - 1) < 5e-6      # measured 1.6e-6


def test_two_particle_energy_has_no_secular_drift_at_estimated_dt(taichi):
    """At Δt = 0.7 × the estimate, the sampled energy of Verlet is exactly
    c + a·cos(2ω̃t) + b·sin(2ω̃t) with ω̃ = (2/Δt)·asin(ωΔt/2); its period mean c, fitted over the
    first and over the last of 100 periods, must agree to 1e-6 (a drift would separate them)."""
    from tibpm.engine import Simulation

    system = two_bonded_particles(R, RHO)
    law = make_law("elastic", {"k": K})
    dt_est = critical_time_step(system, law, tangential=False)
    y = K * np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    mu_inv = 1 / system.mass[0] + 1 / system.mass[1]
    omega = math.sqrt(y * mu_inv)
    assert abs(dt_est * omega / 2 - 1) < 1e-12  # the estimate is exact for one bond
    dt = 0.7 * dt_est
    sim = Simulation(system, law, dt, tangential=False)
    x0 = system.position.copy()
    x0[1, 0] += 0.01 * 2 * R
    sim.x.from_numpy(x0)
    period = 2 * math.pi / omega
    n = int(100 * period / dt) + 2
    energy = []
    for _ in range(n):
        sim.step(1)
        st = sim.state()
        ext = st["position"][1, 0] - st["position"][0, 0] - 2 * R
        ke = 0.5 * np.sum(system.mass[:, None] * st["velocity"] ** 2)
        energy.append(ke + 0.5 * y * ext ** 2)
    energy = np.array(energy)
    t = dt * np.arange(1, n + 1)
    om_num = 2 / dt * math.asin(omega * dt / 2)

    def period_mean(sel):
        basis = np.stack([np.ones(sel.sum()), np.cos(2 * om_num * t[sel]),
                          np.sin(2 * om_num * t[sel])], 1)
        return np.linalg.lstsq(basis, energy[sel], rcond=None)[0][0]

    first = period_mean(t <= period)
    last = period_mean((t > 99 * period) & (t <= 100 * period))
    assert abs(last / first - 1) < 1e-9        # measured 5.3e-13 (the floor of a dynamic run)


def test_every_bond_force_is_zero_at_step_zero(taichi):
    from tibpm.engine import Simulation

    size = np.array([0.004] * 3)
    x, r, box = random_packing(size, 0.5, 0.3e-3, 0.04e-3, seed=1)
    system = build_system(x, r, RHO, 1.1, box)
    law = make_law("maxwell", {"k": [1e4, 1e6], "mu": [10.0, 1.0], "k_e": 1e3})
    sim = Simulation(system, law, 1e-7, tangential=True, moments=True)
    sim.compute_forces()
    assert np.all(sim.bond_normal_force() == 0.0)
    st = sim.state()
    assert np.all(st["force"] == 0.0) and np.all(st["torque"] == 0.0)
    sim.step(1)
    st = sim.state()
    assert np.all(st["force"] == 0.0) and np.all(st["torque"] == 0.0)


def test_rigid_motion_makes_no_bond_force(taichi):
    """A bonded cluster translated by 10 bond lengths and turned by 0.01 rad about a skew axis
    in 1000 kinematic steps: every force and torque stays below 1e-9 of what 1 % strain makes.
    (The bond deformation is incremental; its error for a rigid turn θ in N steps is of order
    θ³/N², here 1e-12 of a bond length.)"""
    from tibpm.engine import Simulation

    x, r, box = cubic_lattice((3, 3, 3), R)
    system = build_system(x, r, RHO, 1.05, box)
    law = make_law("elastic", {"k": K})
    n = 1000
    dt = 1e-6
    sim = Simulation(system, law, dt, tangential=True, moments=True)
    axis = np.array([1.0, 2.0, 3.0]) / math.sqrt(14)
    theta_total, shift = 0.01, np.array([10 * 2 * R, -5 * 2 * R, 3 * 2 * R])
    c = x.mean(0)
    omega = theta_total / (n * dt)

    def placed(k):
        th = theta_total * k / n
        kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        rot = np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * kx @ kx
        return (x - c) @ rot.T + c + shift * k / n

    prev = placed(0)
    worst_f = worst_t = 0.0
    for k in range(1, n + 1):
        new = placed(k)
        sim.x.from_numpy(new)
        sim.v.from_numpy((new - prev) / dt)
        sim.w.from_numpy(np.tile(axis * omega, (len(x), 1)))
        sim.compute_forces()
        st = sim.state()
        worst_f = max(worst_f, np.abs(st["force"]).max())
        worst_t = max(worst_t, np.abs(st["torque"]).max())
        prev = new
    f_one_percent = K * np.pi * system.bond_radius[0] ** 2 / (2 * R) * 0.01 * 2 * R
    assert worst_f < 1e-9 * f_one_percent
    assert worst_t < 1e-9 * f_one_percent * R


def test_history_vectors_round_trip_through_the_bond_frame(taichi):
    """History vectors written in the lab frame read back as their parts normal to each bond
    (to 1e-12), with a 3-arm Maxwell law's five slots each: the bond frame (t1, t2 = n x t1)
    kept in the history is orthonormal and normal to the axis."""
    from tibpm.engine import Simulation

    rng = np.random.default_rng(3)
    size = np.full(3, 3e-3)
    x, r, _ = random_packing(size, 0.45, 0.3e-3, 0.05e-3, seed=2)
    system = build_system(x, r, 1000.0, 1.2, np.array([np.zeros(3), size]))
    law = make_law("maxwell", {"k_e": 1e4, "k": [1e4, 2e4, 3e4], "mu": [1.0, 2.0, 3.0]})
    sim = Simulation(system, law, 1e-6, alpha=0.4, tangential=True, moments=True)
    nb, lay = system.n_bonds, sim.layout
    hist = sim.hist.to_numpy()[:nb]
    n, t1 = hist[:, lay.axis:lay.axis + 3], hist[:, lay.frame:lay.frame + 3]
    assert nb > 20    # bound: a count, not an accuracy
    np.testing.assert_allclose(np.linalg.norm(t1, axis=1), 1.0, atol=1e-14)
    assert np.max(np.abs(np.sum(n * t1, 1))) < 1e-14
    for channel in ("tangential", "bending"):
        vec = rng.normal(0.0, 1e5, (nb, law.history_per_channel, 3))
        sim.set_history_vectors(channel, vec)
        want = vec - np.sum(vec * n[:, None], 2)[..., None] * n[:, None]
        np.testing.assert_allclose(sim.history_vectors(channel), want, rtol=0, atol=1e-12 * 1e5)
    with pytest.raises(ValueError, match="twisting"):
        sim.history_vectors("twisting")


def test_shear_and_bending_history_turn_with_the_bond(taichi):
    """A bond holding a shear force and a bending moment (stress 1e5 Pa in y and z) turned
    rigidly by 0.5 rad about z, normal to the bond, in 2000 kinematic steps: force and moment
    are the turned ones to 1e-6 (the history turns with the smallest rotation from the old to
    the new axis, exact for this turn; a projection onto the new plane with the magnitude
    kept is off by 2.5e-5 here). The remaining error is the chord-velocity error of the
    kinematic turn, ~3e-8 of a bond length."""
    from tibpm.engine import Simulation

    system = two_bonded_particles(R, RHO)
    law = make_law("elastic", {"k": K})
    n, dt, theta = 2000, 1e-6, 0.5
    sim = Simulation(system, law, dt, alpha=0.4, tangential=True, moments=True)
    stress = np.array([0.0, 1.0e5, 2.0e5])
    sim.set_history_vectors("tangential", stress[None])
    sim.set_history_vectors("bending", stress[[0, 2, 1]][None])
    x0 = system.position
    c = x0.mean(0)
    omega = theta / (n * dt)

    def placed(k):
        th = theta * k / n
        rot = np.array([[math.cos(th), -math.sin(th), 0], [math.sin(th), math.cos(th), 0],
                        [0, 0, 1]])
        return (x0 - c) @ rot.T + c, rot

    prev, _ = placed(0)
    sim.compute_forces()
    st0 = sim.state()
    for k in range(1, n + 1):
        new, rot = placed(k)
        sim.x.from_numpy(new)
        sim.v.from_numpy((new - prev) / dt)
        sim.w.from_numpy(np.tile([0.0, 0.0, omega], (2, 1)))
        sim.compute_forces()
        prev = new
    st = sim.state()
    f_want = rot @ st0["force"][0]
    t_want = rot @ st0["torque"][0]
    assert np.linalg.norm(st0["force"][0]) > 0 and np.linalg.norm(st0["torque"][0]) > 0
    # measured 1.2e-11 (force) and 7.8e-9 (torque) of their sizes
    assert np.linalg.norm(st["force"][0] - f_want) < 1e-10 * np.linalg.norm(f_want)
    assert np.linalg.norm(st["torque"][0] - t_want) < 3e-8 * np.linalg.norm(t_want)


# ----------------------------------------------------------------------------- scenes and CLI
def test_scene_at_three_times_critical_step_is_caught(taichi, tmp_path):
    import xarray as xr

    from tibpm.engine import InstabilityError
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import free_vibration

    block = ["packing.cells=[3, 3, 3]", "bonds.tangential=true", "bonds.moments=true",
             "run.duration=0.05"]
    scene = load_scene("free_vibration", block + ["time.safety_factor=3.0"])
    with pytest.raises(InstabilityError) as err:
        free_vibration.run(scene, tmp_path / "bad", progress=False)
    assert "unstable at step" in str(err.value) and "estimate" in str(err.value)
    kept = xr.open_dataset(tmp_path / "bad" / "free_vibration.nc")
    assert kept.attrs["status"].startswith("unstable")
    kept.close()
    scene = load_scene("free_vibration", block)
    path = free_vibration.run(scene, tmp_path / "good", progress=False)
    with xr.open_dataset(path) as ds:
        assert ds.attrs["status"] == "complete"
        assert np.all(np.isfinite(ds.kinetic_energy))


BAD_SCENES = {
    "packing.radius": ("radius = 0.5e-3", "radius = -0.001"),
    "bonds.lambda": ("lambda = 1.05", "lambda = 0.9"),
    "material.density": ("density = 1000.0", "density = 0.0"),
    "packing.cells": ("cells = [2, 1, 1]", 'cells = "two"'),
    "bonds.lamda": ("lambda = 1.05", "lamda = 1.05"),
}


@pytest.mark.parametrize("key", list(BAD_SCENES))
def test_bad_scene_file_names_the_key(tmp_path, capsys, key):
    from tibpm.cli.main import main
    from tibpm.scenes.loader import SCENE_DIR

    good, bad = BAD_SCENES[key]
    text = (SCENE_DIR / "free_vibration.toml").read_text()
    assert good in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(good, bad))
    code = main(["scene", "run", str(path), "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert key in err and "Traceback" not in err
    assert not (tmp_path / "free_vibration.nc").exists()


def test_set_override_and_describe(capsys):
    from tibpm.cli.main import main

    assert main(["scene", "describe", "free_vibration", "--set", "law.k=2.0e6"]) == 0
    out = capsys.readouterr().out
    assert "k = 2000000.0" in out and "k=2000000.0" in out and "bond normal force" in out
    assert main(["scene", "describe", "free_vibration", "--set", "law.k=-1"]) == 2
    capsys.readouterr()
    # switching the law drops the old law's parameters and asks for the new ones by name
    assert main(["scene", "describe", "free_vibration", "--set", "law.name=burgers"]) == 2
    assert "k_m" in capsys.readouterr().err
    burgers = ["law.name=burgers", "law.k_m=1e4", "law.mu_m=1e3", "law.k_k=1e4", "law.mu_k=1e2"]
    assert main(["scene", "describe", "free_vibration"]
                + [a for s in burgers for a in ("--set", s)]) == 0
    assert "bond normal force (burgers" in capsys.readouterr().out


def test_interrupted_write_leaves_no_file(tmp_path, monkeypatch):
    import xarray as xr

    from tibpm.io.record import write_record

    ds = xr.Dataset({"a": ("x", np.arange(3.0), {"units": "1", "long_name": "a"})})

    def boom(self, path, **kw):
        open(path, "wb").write(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(KeyboardInterrupt):
        write_record(ds, tmp_path / "r.nc")
    assert list(tmp_path.iterdir()) == []


def test_scene_name_finds_the_checkout_scenes_folder(monkeypatch):
    """NAME finds ./scenes/NAME.toml first; the repository's scenes/ holds user scenes."""
    from pathlib import Path

    from tibpm.scenes.loader import load_scene

    monkeypatch.chdir(Path(__file__).resolve().parents[2])
    scene = load_scene("rheometer_burgers")
    assert scene.runner == "oscillatory_shear" and scene.law_name == "burgers"
    assert scene.source.endswith("scenes/rheometer_burgers.toml")
    assert load_scene("rheometer_compression")["run"]["mode"] == "compression"
