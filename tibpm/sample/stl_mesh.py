"""Triangle meshes from STL files (ASCII or binary) for mesh walls, read with numpy-stl
(``pip install "tibpm[mesh]"``) or, when that is missing, trimesh; in numpy, before Taichi
starts (a scene's [[wall]] file is read when the scene loads)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def read_stl(path) -> np.ndarray:
    """The triangles (T, 3, 3) of an STL file, in the file's units."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"STL file {str(path)!r} not found")
    try:
        from stl import mesh as stl_mesh
    except ImportError:
        stl_mesh = None
    if stl_mesh is not None:
        triangles = np.asarray(stl_mesh.Mesh.from_file(str(path)).vectors, float)
    else:
        try:
            import trimesh
        except ImportError as err:
            raise ImportError(f"reading {str(path)!r} needs numpy-stl or trimesh: "
                              'pip install "tibpm[mesh]"') from err
        triangles = np.asarray(trimesh.load(str(path), force="mesh").triangles, float)
    if triangles.ndim != 3 or triangles.shape[1:] != (3, 3) or not len(triangles):
        raise ValueError(f"STL file {str(path)!r}: no triangles read")
    return triangles
