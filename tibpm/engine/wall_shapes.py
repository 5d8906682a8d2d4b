"""Wall geometry: a wall (:class:`~tibpm.engine.terms.walls.Wall`) as surface elements, and
the closest point of an element to a particle centre, on the host (numpy) and on Taichi.

An element is one of ELEMENT_KINDS, stored as a kind code, its wall's index, an origin o (m,
relative to the wall's ``point``), three vectors a, u, w and a radius:

- plane: a the unit normal (one-sided: the particles on the side a points to);
- cylinder_inside / cylinder_outside: a the unit axis through o, radius;
- disc: centre o, a the unit normal, radius (two-sided: a thin plate);
- rectangle: centre o, a the unit normal, u and w the half-edge vectors (m) (two-sided);
- triangle: vertex o, u = B − A, w = C − A (m), a the unit normal (two-sided), one of the
  triangles of a mesh wall.

A two-sided element's contact is with its closest point q to the centre x: distance |x − q|,
normal (x − q)/|x − q|, on the face or on the boundary (edge, vertex). Of one mesh's triangles a
boundary contact is left out when it lies in the plane of a triangle touched on its face, or is
the same point as an earlier triangle's boundary contact: one contact on a meshed flat face or
a convex edge.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

vec = ti.types.vector(3, ti.f64)
ELEMENT_KINDS = ("plane", "cylinder_inside", "cylinder_outside", "disc", "rectangle",
                 "triangle")
PLANE, CYL_IN, CYL_OUT, DISC, RECTANGLE, TRIANGLE = range(6)


def triangle_normals(triangles: np.ndarray) -> np.ndarray:
    """Unit normals (T, 3) of triangles (T, 3, 3) m; raises on a degenerate one."""
    cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    size = np.linalg.norm(cross, axis=1)
    bad = np.flatnonzero(~(size > 0))
    if len(bad):
        raise ValueError(f"mesh triangle {int(bad[0])} = {triangles[bad[0]].tolist()} has zero "
                         "area")
    return cross / size[:, None]


def wall_elements(wall) -> list[tuple]:
    """The elements of one wall: a list of (kind code, origin (3,), a (3,), u (3,), w (3,),
    radius), origins relative to ``wall.point``."""
    zero = np.zeros(3)
    a = np.asarray(wall.normal, float)
    if wall.kind in ("plane", "cylinder_inside", "cylinder_outside", "disc"):
        return [(ELEMENT_KINDS.index(wall.kind), zero, a, zero, zero, float(wall.radius))]
    if wall.kind == "rectangle":
        u = np.asarray(wall.edge, float)
        u = u - (u @ a) * a
        u /= np.linalg.norm(u)
        w = np.cross(a, u)
        return [(RECTANGLE, zero, a, 0.5 * wall.size[0] * u, 0.5 * wall.size[1] * w, 0.0)]
    tri = np.asarray(wall.triangles, float) - np.asarray(wall.point, float)
    normals = triangle_normals(tri)
    return [(TRIANGLE, t[0], n, t[1] - t[0], t[2] - t[0], 0.0) for t, n in zip(tri, normals)]


@ti.func
def closest_on_triangle(p, a, ab, ac):
    """The point of triangle (a, a + ab, a + ac) closest to p, and 1 when it is inside the
    face, 0 on an edge or a vertex (Ericson, Real-Time Collision Detection, 5.1.5)."""
    ap = p - a
    d1, d2 = ab.dot(ap), ac.dot(ap)
    bp = ap - ab
    d3, d4 = ab.dot(bp), ac.dot(bp)
    cp = ap - ac
    d5, d6 = ab.dot(cp), ac.dot(cp)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    q = a
    face = 0
    if d1 <= 0.0 and d2 <= 0.0:
        q = a
    elif d3 >= 0.0 and d4 <= d3:
        q = a + ab
    elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        q = a + ab * (d1 / (d1 - d3))
    elif d6 >= 0.0 and d5 <= d6:
        q = a + ac
    elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        q = a + ac * (d2 / (d2 - d6))
    elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        q = a + ab + (ac - ab) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    else:
        denom = 1.0 / (va + vb + vc)
        q = a + ab * (vb * denom) + ac * (vc * denom)
        face = 1
    return q, face


@ti.func
def closest_on_sheet(kind, p, o, a, u, w, radius):
    """The closest point of a two-sided element (disc, rectangle, triangle) to p, and 1 when
    it lies inside the face (0 on the boundary)."""
    q, face = o, 1
    if kind == DISC:
        r = p - o
        flat = r - r.dot(a) * a
        rho = flat.norm()
        q = o + flat
        if rho > radius:
            q = o + flat * (radius / rho)
            face = 0
    elif kind == RECTANGLE:
        r = p - o
        s = r.dot(u) / u.norm_sqr()
        t = r.dot(w) / w.norm_sqr()
        if ti.abs(s) >= 1.0 or ti.abs(t) >= 1.0:
            face = 0
        q = o + ti.min(ti.max(s, -1.0), 1.0) * u + ti.min(ti.max(t, -1.0), 1.0) * w
    else:
        q, face = closest_on_triangle(p, o, u, w)
    return q, face


@ti.func
def element_contact(kind, p, o, a, u, w, radius):
    """(distance of the centre p from the element's surface m, unit normal toward p, the
    closest point q, 1 if q is inside a face). One-sided shapes (plane, cylinders) give the
    signed distance; a centre on a two-sided element's surface takes its normal a."""
    dist, n, q, face = 0.0, a, o, 1
    r = p - o
    if kind == PLANE:
        dist = r.dot(a)
        q = p - dist * a
    elif kind == CYL_IN or kind == CYL_OUT:
        perp = r - r.dot(a) * a
        rho = perp.norm()
        n = perp / ti.max(rho, 1e-300)
        dist = rho - radius
        if kind == CYL_IN:
            n, dist = -n, radius - rho
        q = p - dist * n
    else:
        q, face = closest_on_sheet(kind, p, o, a, u, w, radius)
        d = p - q
        dist = d.norm()
        if dist > 0.0:
            n = d / dist
        elif r.dot(a) < 0.0:
            n = -a
    return dist, n, q, face
