"""The gravity-flow scene's wall-shear read-out by value: τ_walls = Σ|F_z| on the four side
walls / (perimeter × H), H the top layer's mean height above the floor plus its radius, with
the cup's perimeter 2 (a + b) and area a b of the box its spheres fill (a, b its widths:
max(x + r) − min(x − r)). Exact arithmetic on set numbers (bound 1e-14 relative). Planted
fault caught: the perimeter taken as a + b (τ_walls doubled), which the scene tests, asking
only τ_walls > 0, let through."""

import numpy as np
import pytest


def test_cup_perimeter_and_area_are_those_of_the_filled_box(taichi, tmp_path):
    from tibpm.scenes import gravity_flow as gf
    from tibpm.scenes.loader import load_scene

    scene = load_scene("gravity_flow_friction", ["packing.box=[3e-3,3e-3,8e-3]",
                                                 "run.duration=0.001", "run.vtk=false"])
    col = gf.build_column(scene, tmp_path)
    s = col.system
    widths = ((s.position + s.radius[:, None]).max(0) - (s.position - s.radius[:, None]).min(0))
    assert col.perimeter == pytest.approx(2 * (widths[0] + widths[1]), rel=1e-14)
    assert col.area == pytest.approx(widths[0] * widths[1], rel=1e-14, abs=0)


def test_wall_shear_is_side_force_over_perimeter_times_height():
    from tibpm.scenes.gravity_flow import sample_row

    x = np.array([[0.0, 0.0, 1e-3], [0.0, 0.0, 5e-3], [1e-3, 0.0, 5e-3]])
    top = np.array([False, True, True])
    forces = np.array([[0.0, 0.0, -2.0], [0.1, 0.0, 0.3], [0.0, 0.2, -0.5], [0.0, 0.0, 0.0],
                       [0.0, 0.0, 0.7]])
    index = {"bottom": [0], "sides": [1, 2, 3, 4]}
    rows = {k: [] for k in ("time", "height", "outflow", "outflow_mass", "bottom_force",
                            "side_force", "floor_force", "wall_shear")}
    perimeter, z_floor, r_top = 0.016, 0.0, 0.5e-3
    sample_row(rows, 0.1, x, forces, index, z_floor, top, r_top, np.ones(3), perimeter)
    height = 5e-3 + r_top - z_floor
    assert rows["height"][0] == pytest.approx(height, rel=1e-14)
    assert rows["wall_shear"][0] == pytest.approx((0.3 + 0.5 + 0.0 + 0.7) / (perimeter * height),
                                                  rel=1e-14)
    assert rows["bottom_force"][0] == pytest.approx(2.0, rel=1e-14)
