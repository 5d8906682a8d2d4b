"""The force of every wall shape on a sphere it overlaps by δ, against Hertz: at rest, one
force computation, F = 4/3 E* √R δ^{3/2} along the contact normal (R* = the sphere's radius
R for every wall; E* of the sphere's and the wall's materials), zero for a sphere a gap of
δ away. One sphere on each face (plane, inside and outside a cylinder, disc, rectangle,
triangle of a mesh) and one on each sheet's boundary (disc rim, rectangle side, triangle
edge: normal from the boundary point; at 45° to the face, at the rim 0.3 mm past it).
δ = R/100. Measured error ≤ 3.3e-13 (round-off of δ = R − |x − q| at |x| ~ 0.04 m); bound 1e-11 (round-off only: room for a
changed order of operations). Planted faults caught: a plane's distance × 1.01, a
cylinder's radius × 1.05 (inside or outside), the disc's rim at 1.2 radii, the rectangle's
half-width along w doubled, the triangle's barycentric weights swapped."""

import math

import numpy as np

from tibpm.engine import ContactMaterial, Simulation, Wall, Walls
from tibpm.engine.contact_law import pair_constants
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R = 1.0e-3
DELTA = 1.0e-5
MAT = ContactMaterial(E=1e8, nu=0.3, restitution=0.3, friction=0.5)
STEEL = ContactMaterial(E=2e9, nu=0.25, restitution=0.5, friction=0.2)
BOUND = 1e-11
S = (R - DELTA) / math.sqrt(2.0)     # each component of a 45° centre offset at distance R − δ
H = 0.3e-3                           # the disc-rim sphere: 0.3 mm beyond the rim, V below it
V = math.sqrt((R - DELTA) ** 2 - H * H)

TRI_A = np.array([0.01, -0.015, 0.0])
TRIANGLE = np.array([[TRI_A, TRI_A + [4e-3, 0, 0], TRI_A + [0, 4e-3, 0]]])
WALLS = [Wall("plane", point=(0, 0, -0.03), normal=(0, 0, 1), material=STEEL),
         Wall("cylinder_inside", point=(0, 0, 0), normal=(0, 0, 1), radius=0.04, material=STEEL),
         Wall("cylinder_outside", point=(0.01, 0.02, 0), normal=(0, 0, 1), radius=2e-3,
              material=STEEL),
         Wall("disc", point=(-0.01, 0, 0), normal=(0, 0, 1), radius=2e-3, material=STEEL),
         Wall("rectangle", point=(-0.01, 0.015, 0), normal=(0, 0, 1), size=(4e-3, 2e-3),
              edge=(1, 0, 0), material=STEEL),
         Wall("mesh", triangles=TRIANGLE, material=STEEL)]
# (centre, unit normal of the contact on the sphere): touching by δ
TOUCHING = [
    ((0, 0, -0.03 + R - DELTA), (0, 0, 1)),                               # plane
    ((0.04 - R + DELTA, 0, 0), (-1, 0, 0)),                               # inside the cylinder
    ((0.01 + 2e-3 + R - DELTA, 0.02, 0), (1, 0, 0)),                      # outside the cylinder
    ((-0.01 + 1e-3, 0, R - DELTA), (0, 0, 1)),                            # disc face
    ((-0.01 - 2e-3 - H, 0, -V), (-H, 0, -V)),                             # disc rim, below
    ((-0.01 + 1e-3, 0.015 + 0.5e-3, -(R - DELTA)), (0, 0, -1)),           # rectangle face, below
    ((-0.01 + 0.5e-3, 0.015 + 1e-3 + S, S), (0, 1, 1)),                   # rectangle's +w side
    (tuple(TRI_A + [1e-3, 2.5e-3, R - DELTA]), (0, 0, 1)),                # triangle face
    (tuple(TRI_A + [1e-3, -S, S]), (0, -1, 1)),                           # triangle's AB edge
]
# a gap of δ: no force
APART = [(0, 0.01, -0.03 + R + DELTA), (-0.04 + R + 0.01 - DELTA, 0.01, 0.01),
         (0.01 - 2e-3 - R - DELTA, 0.02, 0), (-0.01, -1e-3, -(R + DELTA))]


def test_every_wall_shape_pushes_with_the_hertz_force_of_its_overlap(taichi):
    centres = [c for c, _ in TOUCHING] + APART
    system = build_system(np.array(centres, float), [R] * len(centres), 2500.0, 1.0,
                          np.array([[-0.05] * 3, [0.05] * 3]))
    assert system.n_bonds == 0
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), 1e-7, tangential=False,
                     terms=[Walls(WALLS, MAT, tangential=False)])
    sim.compute_forces()
    force = sim.state()["force"]
    e_star = pair_constants(MAT, STEEL, "hertz")[0]
    hertz = 4.0 / 3.0 * e_star * math.sqrt(R) * DELTA ** 1.5
    normals = np.array([n for _, n in TOUCHING], float)
    want = hertz * normals / np.linalg.norm(normals, axis=1)[:, None]
    err = np.abs(force[:len(TOUCHING)] - want).max(axis=1) / hertz
    # bound: round-off of δ = R − |x − q| (measured 3.3e-13), room for another machine's
    assert err.max() <= BOUND, np.array2string(err, precision=3)
    assert np.all(force[len(TOUCHING):] == 0.0), force[len(TOUCHING):]
