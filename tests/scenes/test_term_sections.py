"""Scene keys of the process terms (:mod:`tibpm.scenes.schema`, made into terms by
:mod:`tibpm.scenes.build`): a scene lists contacts, rolling resistance, walls (a plane and an
STL mesh), breakage and local damping; the loader checks every key and names a bad one;
``scene_terms`` builds the terms with the values given; the scene's TOML text reads back to
the same scene; a runner without these terms refuses them; a free-vibration scene with a floor
runs."""

import numpy as np
import pytest

from tibpm.scenes.loader import SceneError, load_scene_text
from tibpm.scenes import build as common

from factories import box_triangles, write_stl

BASE = """
scene = "free_vibration"
[run]
duration = 2e-4
samples = 5
"""

PROCESS = """
[contact_material]
E = 2e7
friction = 0.4
restitution = 0.5
[contacts]
model = "hertz"
skin = 1e-4
[rolling]
friction = 0.05
[breakage]
strain = 0.02
[damping]
local = 0.2
[[wall]]
kind = "plane"
point = [0.0, 0.0, -0.5e-3]
E = 1e9
velocity = [0.0, 0.0, 1e-3]
[[wall]]
kind = "mesh"
stl = "box.stl"
scale = 1e-3
"""


def scene_with(tmp_path, text):
    (tmp_path / "box.stl").exists() or write_stl(tmp_path / "box.stl",
                                                  box_triangles((-5, -5, -10), (5, 5, -2)))
    path = tmp_path / "scene.toml"
    path.write_text(BASE + text)
    return load_scene_text(path.read_text(), str(path))


def test_scene_lists_the_process_terms(taichi, tmp_path):
    from tibpm.engine import BondBreakage, Contacts, LocalDamping, Walls

    scene = scene_with(tmp_path, PROCESS)
    terms = common.scene_terms(scene)
    kinds = [type(t) for t in terms]
    assert kinds == [BondBreakage, Contacts, Walls, LocalDamping]
    breakage, contacts, walls, damping = terms
    assert breakage.strain == 0.02 and damping.alpha == 0.2
    assert contacts.material.E == 2e7 and contacts.material.friction == 0.4
    assert contacts.skin == 1e-4 and contacts.rolling.friction == 0.05
    assert walls.rolling.friction == 0.05
    plane, mesh = walls.walls
    assert plane.material.E == 1e9 and plane.motion.velocity == (0.0, 0.0, 1e-3)
    assert mesh.kind == "mesh" and len(mesh.triangles) == 12
    assert np.isclose(mesh.triangles[:, :, 2].min(), -10e-3)
    again = load_scene_text(scene.to_toml(), "again")
    assert again.sections == scene.sections


@pytest.mark.parametrize("text, named", [
    ('[contacts]\nmodel = "hertzz"', "contacts.model = 'hertzz'"),
    ("[contact_material]\nnu = 0.6", "contact_material.nu = 0.6"),
    ("[rolling]\ndamping = 0.1", "rolling.friction"),
    ("[contacts]\nskin = 1e-4", "contacts.model"),
    ('[[wall]]\nkind = "disc"', "wall[0].radius"),
    ('[[wall]]\nkind = "plane"\n[[wall]]\nkind = "cone"', "wall[1].kind = 'cone'"),
    ('[[wall]]\nkind = "mesh"\nstl = "none.stl"', "wall[0].stl = 'none.stl'"),
    ('[[wall]]\nkind = "plane"\ncolour = 1', "wall[0].colour"),
    ('[[wall]]\nkind = "plane"\nnormal = [0, 0, 0]', "wall[0]: wall normal"),
    ("[breakage]\nshear = -1.0", "breakage.shear = -1.0"),
])
def test_bad_process_keys_are_named(taichi, tmp_path, text, named):
    with pytest.raises(SceneError, match=named.replace("[", r"\[").replace("]", r"\]")):
        common.scene_terms(scene_with(tmp_path, text))


def test_a_runner_without_contacts_refuses_them(tmp_path):
    text = '[contacts]\nmodel = "hertz"\n'
    with pytest.raises(SceneError, match=r"\[contacts\].*without contacts"):
        common.refuse_gravity(scene_with(tmp_path, text), "no gravity here")


def test_free_vibration_scene_runs_with_a_floor(taichi, tmp_path):
    from tibpm.scenes import free_vibration

    text = '[[wall]]\nkind = "plane"\npoint = [0.0, 0.0, -0.45e-3]\n'
    scene = scene_with(tmp_path, text)
    assert "walls" in " ".join(common.describe_terms(scene))
    path = free_vibration.run(scene, tmp_path, progress=False)
    assert path.exists()
