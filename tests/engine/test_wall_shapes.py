"""Finite walls and meshes against analytic answers: a disc and a rectangle carry
the spheres resting on their faces (reaction m g to 1e-6, the Hertz static overlap of one
contact to 1e-4), let the spheres beyond their rims fall freely (z = z₀ − g t²/2), push a
sphere that lands on the rim away from the rim point (the force along x − q); a box read from
an STL file (two triangles a face) carries spheres on its top face (on the diagonal two
triangles share, and just beside it) and on its floor from inside with one Hertz contact
each, records the torque Σ (q − point) × F, and moving up at a set speed lifts them at it."""

import numpy as np
import pytest

from tibpm.engine import ContactMaterial, Gravity, Motion, Simulation, Wall, Walls
from tibpm.sample.system import build_system

from factories import box_triangles, write_stl
from test_walls import G, LAW, MAT, R, RHO, static_overlap  # noqa: E402

STEPS, DT = 3000, 1e-5  # 0.03 s: the damped contact (e = 0.3) comes to rest
SMOOTH = ContactMaterial(E=MAT.E, nu=MAT.nu, restitution=MAT.restitution, friction=0.0)


def spheres(centres):
    """Spheres of radius R at ``centres`` (m), far enough apart not to bond."""
    system = build_system(np.asarray(centres, float), [R] * len(centres), RHO, 1.0,
                          np.array([[-0.05] * 3, [0.05] * 3]))
    assert system.n_bonds == 0
    return system


def run_on(walls, centres, steps=STEPS, material=SMOOTH):
    system = spheres(centres)
    term = Walls(walls, material, tangential=False)
    sim = Simulation(system, LAW, DT, terms=[Gravity((0, 0, -G)), term], tangential=False)
    return sim, term, system


def free_fall(z0, t):
    return z0 - 0.5 * G * t * t


def test_disc_face_carries_and_rim_lets_fall(taichi):
    """Disc of radius 5R in z = 0: sphere 0 rests over the face near the rim (ρ = 4.5R),
    sphere 1 is dropped with its centre 0.5R beyond the rim and is pushed off it (first force
    along x − q, q the rim point, to 1e-12 rad; after 0.05 s it is below the disc moving
    outward), sphere 2 (1.01R beyond the rim) falls freely (to 1e-12 m)."""
    disc = Wall("disc", radius=5 * R, material=SMOOTH)
    centres = [(4.5 * R, 0, R), (0, 5.5 * R, R), (-6.01 * R, 0, R)]
    sim, walls, system = run_on([disc], centres)
    first = None
    for _ in range(2000):
        sim.step(1)
        f1 = sim.state()["force"][1]
        if first is None and np.linalg.norm(f1) > 0:
            x1 = sim.x.to_numpy()[1]
            rim = np.array([0.0, 5 * R, 0.0])
            away = (x1 - rim) / np.linalg.norm(x1 - rim)
            first = np.linalg.norm(np.cross(f1, away)) / np.linalg.norm(f1)  # sin of the angle
    assert first is not None and first < 1e-12, first
    sim.step(STEPS)
    x = sim.x.to_numpy()
    mg = system.mass[0] * G
    assert abs(walls.record(sim)["wall_force"][0][0][2] / -mg - 1) < 1e-12   # measured 0
    assert abs((R - x[0, 2]) / static_overlap(mg) - 1) < 1e-9   # measured 4.4e-12
    assert x[1, 2] < -2 * R and sim.v.to_numpy()[1, 1] > 0
    assert abs(x[2, 2] - free_fall(R, sim.time)) < 1e-12


def test_rectangle_carries_inside_and_not_beyond_its_sides(taichi):
    """Rectangle 6R × 4R (edge along x) in z = 0: a sphere over the face near a corner rests
    (m g to 1e-6, one Hertz contact to 1e-4); spheres 1.01R beyond the x side and beyond the
    y side fall freely (to 1e-12 m)."""
    rect = Wall("rectangle", size=(6 * R, 4 * R), edge=(1, 0, 0), material=SMOOTH)
    centres = [(2.5 * R, 1.5 * R, R), (4.01 * R, -0.5 * R, R), (-2 * R, -3.01 * R, R)]
    sim, walls, system = run_on([rect], centres)
    sim.step(STEPS)
    x = sim.x.to_numpy()
    mg = system.mass[0] * G
    assert abs(walls.record(sim)["wall_force"][0][0][2] / -mg - 1) < 1e-12   # measured 0
    assert abs((R - x[0, 2]) / static_overlap(mg) - 1) < 1e-9   # measured 4.4e-12
    for p in (1, 2):
        assert abs(x[p, 2] - free_fall(R, sim.time)) < 1e-12


@pytest.mark.parametrize("speed", [0.0, 2e-3])
def test_stl_box_carries_spheres_with_one_contact_each(taichi, tmp_path, speed):
    """A box [−5R, 5R]² × [−10R, 0] written to STL in mm and read with scale 1e-3: sphere 0
    on the top face's centre (on the diagonal of its two triangles), sphere 1 0.005R beside
    the diagonal, sphere 2 inside on the floor. Each rests on one Hertz contact (overlap to
    1e-4), the box carries 3 m g (to 1e-6), its torque about its point is
    Σ (q − point) × (0, 0, −m g) (to 1e-6), and moving up at 2 mm/s it lifts them at that
    speed (to 1e-6 m/s)."""
    stl = tmp_path / "box.stl"
    write_stl(stl, box_triangles((-5e3 * R, -5e3 * R, -10e3 * R), (5e3 * R, 5e3 * R, 0.0)))
    box = Wall.from_stl(stl, scale=1e-3, material=SMOOTH,
                        motion=Motion(velocity=(0, 0, speed)))
    assert len(box.triangles) == 12
    centres = [(0.0, 0.0, R), (2 * R, 2.005 * R, R), (0.0, -3 * R, -9 * R)]
    floor = [0.0, 0.0, -10 * R]
    sim, walls, system = run_on([box], centres)
    sim.step(STEPS)
    x, v = sim.x.to_numpy(), sim.v.to_numpy()
    mg = system.mass[0] * G
    lift = speed * sim.time
    rec = walls.record(sim)
    assert abs(rec["wall_force"][0][0][2] / (-3 * mg) - 1) < 1e-9     # measured 3.9e-12
    for p, surface in ((0, 0.0), (1, 0.0), (2, floor[2])):
        overlap = R - (x[p, 2] - surface - lift)
        assert abs(overlap / static_overlap(mg) - 1) < 1e-9, p   # measured 2.7e-11
    arm = np.array([[x[p, 0], x[p, 1], 0.0] for p in range(3)])
    torque = np.cross(arm, [0.0, 0.0, -mg]).sum(axis=0)
    assert np.abs(rec["wall_torque"][0][0] - torque).max() < 1e-6 * mg * 3 * R
    assert np.abs(v[:, 2] - speed).max() < 1e-9     # measured 5.6e-14 m/s


def test_bad_walls_are_named(taichi):
    with pytest.raises(ValueError, match="size"):
        Wall("rectangle", size=(1e-3, 0.0))
    with pytest.raises(ValueError, match="edge"):
        Wall("rectangle", size=(1e-3, 1e-3), edge=(0, 0, 2))
    with pytest.raises(ValueError, match="radius"):
        Wall("disc")
    with pytest.raises(ValueError, match="triangle 0"):
        Wall("mesh", triangles=np.zeros((1, 3, 3)))
    with pytest.raises(FileNotFoundError, match="nothing.stl"):
        Wall.from_stl("nothing.stl")
