"""A scene's own force terms ([[wall]] of every shape, [contacts], [breakage]) reach its record
(free_vibration: the scene that takes them; the cup scenes build their own and refuse them):
each term's ``record(sim)`` at every sample (wall_force, wall_torque, broken_bonds, ...), the
values per bond at the last sample."""

import numpy as np
import xarray as xr

from factories import box_triangles, write_stl
from tibpm.scenes.loader import load_scene_text

WALLS = """
[contacts]
model = "hertz"
[breakage]
strain = 0.02
[[wall]]
kind = "plane"
point = [0.0, 0.0, -0.45e-3]
[[wall]]
kind = "cylinder_inside"
point = [0.5e-3, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
radius = 0.48e-3
[[wall]]
kind = "cylinder_outside"
point = [0.5e-3, 0.0, 3e-3]
normal = [1.0, 0.0, 0.0]
radius = 0.5e-3
[[wall]]
kind = "disc"
point = [0.0, 0.0, 0.45e-3]
normal = [0.0, 0.0, 1.0]
radius = 1e-3
[[wall]]
kind = "rectangle"
point = [0.0, 0.48e-3, 0.0]
normal = [0.0, 1.0, 0.0]
size = [2e-3, 2e-3]
[[wall]]
kind = "mesh"
stl = "box.stl"
scale = 1e-3
"""
SHAPES = 6


def _scene(tmp_path, runner_text, process_text):
    write_stl(tmp_path / "box.stl", box_triangles((-5, -5, -10), (5, 5, -2)))
    path = tmp_path / "scene.toml"
    path.write_text(runner_text + process_text)
    return load_scene_text(path.read_text(), str(path))


def test_free_vibration_records_its_walls_contacts_and_breakage(taichi, tmp_path):
    from tibpm.scenes import free_vibration

    scene = _scene(tmp_path, 'scene = "free_vibration"\n[run]\nstretch = 0.05\n'
                             'duration = 2e-4\nsamples = 5\n', WALLS)
    ds = xr.open_dataset(free_vibration.run(scene, tmp_path, progress=False)).load()
    n = ds.sizes["time"]
    assert ds.wall_force.dims == ("time", "wall", "axis") and ds.wall_force.shape == (n, SHAPES, 3)
    assert ds.wall_torque.shape == (n, SHAPES, 3) and ds.wall_force.attrs["units"] == "N"
    touched = np.abs(ds.wall_force.values).max(axis=(0, 2)) > 0
    assert touched[0] and touched[1] and touched[3], touched   # floor, tight tube, lid disc
    assert np.abs(ds.wall_force.values[0]).max() == 0        # no contact before the first step
    assert ds.broken_bonds.dims == ("time",) and int(ds.broken_bonds[-1]) == 1
    assert ds.bond_broken_time.dims == ("bond",) and float(ds.bond_broken_time[0]) >= 0
    assert ds.bond_broken_at.dims == ("bond", "axis")
    assert ds.neighbour_rebuilds.dims == ("time",)
    assert list(ds.axis.values) == ["x", "y", "z"]

