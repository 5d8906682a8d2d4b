"""Set-ups several test files build alike, in one place: imported as ``from factories import ...``
from every test folder (``tests`` is on pytest's ``pythonpath``). Each returns what the tests
built by hand before, with the same numbers."""

import numpy as np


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


