"""Set-ups several test files build alike, in one place: imported as ``from factories import ...``
from every test folder (``tests`` is on pytest's ``pythonpath``). Each returns what the tests
built by hand before, with the same numbers."""

import numpy as np


RADIUS = 0.5e-3     # m, the lattices' particle radius
DENSITY = 1000.0    # kg/m³


# ----------------------------------------------------------------------------- samples
def two_bonded_particles(radius=RADIUS, density=DENSITY):
    """Two touching particles of radius ``radius`` on the x axis (centres 0 and 2r), one bond
    between them, in the box [−r, 3r] × [−r, r]²."""
    from tibpm.sample.system import build_system

    x = np.array([[0.0, 0.0, 0.0], [2 * radius, 0.0, 0.0]])
    box = np.array([[-radius] * 3, [3 * radius, radius, radius]])
    system = build_system(x, [radius, radius], density, 1.05, box)
    assert system.n_bonds == 1
    return system


def cubic_slab(layers, lateral=(3, 3), radius=RADIUS, radius_mode="area_matched",
               fraction=1.0):
    """A cubic lattice of ``lateral`` cells by ``layers`` layers, periodic in x and y, the
    bottom layer group 1 and the top layer group 2 (the plates): (system, height between the
    plates' centres (m), lateral area (m²))."""
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    x, r, box = cubic_lattice([*lateral, layers], radius)
    z = x[:, 2]
    group = np.where(z == z.min(), 1, np.where(z == z.max(), 2, 0))
    system = build_system(x, r, DENSITY, 1.05, box, (True, True, False), group, radius_mode,
                          fraction)
    return system, float(z.max() - z.min()), float(np.prod(system.box_size[:2]))


def periodic_cubic(cells=(4, 4, 4), radius=RADIUS):
    """A fully periodic cubic lattice of ``cells``, one bond a neighbour pair."""
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    x, r, box = cubic_lattice(cells, radius)
    return build_system(x, r, DENSITY, 1.05, box, (True, True, True))


def periodic_random(seed=5, side=3e-3):
    """A fully periodic random packing in a cube of side ``side`` (m): solid fraction 0.55,
    radii 0.3 ± 0.05 mm, bonds to 1.15 × the sum of radii."""
    from tibpm.sample.packing import random_packing
    from tibpm.sample.system import build_system

    size = np.full(3, side)
    x, r, _ = random_packing(size, 0.55, 0.3e-3, 0.05e-3, seed=seed, periodic=(True,) * 3)
    return build_system(x, r, DENSITY, 1.15, np.array([np.zeros(3), size]), periodic=(True,) * 3)


def cubic_cup(cells=(4, 4, 5), radius=RADIUS):
    """A cubic lattice of ``cells`` periodic along no axis: the sample a cup's walls hold."""
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    x, r, box = cubic_lattice(cells, radius)
    return build_system(x, r, DENSITY, 1.05, box, (False, False, False))


# ----------------------------------------------------------------------------- an STL box

def box_triangles(lo, hi):
    """The 12 triangles (12, 3, 3) of the box [lo, hi] (m), two a face."""
    c = np.array([[lo[0] if i & 1 == 0 else hi[0], lo[1] if i & 2 == 0 else hi[1],
                   lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return np.array([[c[a], c[b], c[k]] for a, b, k, _ in quads]
                    + [[c[a], c[k], c[d]] for a, _, k, d in quads])


def write_stl(path, triangles):
    """Write ``triangles`` (n, 3, 3) to the STL file ``path`` with numpy-stl."""
    from stl import mesh as stl_mesh

    box = stl_mesh.Mesh(np.zeros(len(triangles), dtype=stl_mesh.Mesh.dtype))
    box.vectors[:] = triangles
    box.save(str(path))




# ----------------------------------------------------------------------------- data files
def noisy_sweep_csv(path, omega, seed: int, noise: float = 0.02):
    """Write material 1's G′, G″ at ``omega`` (rad/s) with ``noise`` relative Gaussian noise
    (``numpy.random.default_rng(seed)``, G′ then G″) as a rheometer CSV; return ``path``."""
    from tibpm.analysis import viscoelastic as ve

    rng = np.random.default_rng(seed)
    gp, gpp = ve.moduli("maxwell", ve.MATERIAL_1, omega)
    n = len(omega)
    np.savetxt(path, np.c_[omega, gp * (1 + noise * rng.standard_normal(n)),
                           gpp * (1 + noise * rng.standard_normal(n))], delimiter=",",
               header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
    return path
