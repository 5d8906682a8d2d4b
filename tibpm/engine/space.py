"""The space a simulation runs in: the box lengths (3,) m, which axes are periodic, and the one
Taichi-side minimum image (the formula: :func:`tibpm.sample.periodic_image.wrap`).

A deforming periodic cell (:class:`tibpm.engine.cell.DeformingCell`) is a space whose images
follow H(t) = (I + E(t)) H0; it also runs at each step's beginning and adds the affine
acceleration of the particles, which this plain box does not.
"""


import numpy as np
import taichi as ti

from tibpm.laws.base import held as lv
from tibpm.sample.periodic_image import wrap


class Space:
    """box_size: the three box lengths (m), periodic: three flags; None takes the system's
    (``BondedSystem.box_size``, ``.periodic``) when the Simulation binds the space."""

    #: a deforming cell: bond images move with the cell, and the space runs at each step's
    #: beginning (only the serial and thread-pool paths, with atomic adds, run those)
    deforms = False

    def __init__(self, box_size=None, periodic=None):
        self.box_size = None if box_size is None else np.asarray(box_size, float).reshape(3)
        self.periodic = None if periodic is None else tuple(bool(p) for p in periodic)

    def bind(self, system):
        """Fill the lengths and flags not given from ``system``; allocate the box field."""
        if self.box_size is None:
            self.box_size = np.asarray(system.box_size, float)
        if self.periodic is None:
            self.periodic = tuple(bool(p) for p in system.periodic)
        self.box = ti.Vector.field(3, ti.f64, ())
        self.box[None] = self.box_size.tolist()

    # ------------------------------------------------------------- Taichi side
    def box_values(self):
        """The three box lengths (m) as Taichi values (compile time, inside a kernel)."""
        return [self.box[None][a] for a in ti.static(range(3))]

    def wrap_axes(self, d, box):
        """d (3 values, m) wrapped to the nearest image along the periodic axes of the box
        ``box`` (3 values, m), ignoring any deformation (the contacts' cell list)."""
        out = list(d)
        for a in range(3):
            if self.periodic[a]:
                out[a] = lv(wrap(d[a], box[a], ti.round))
        return out

    def image(self, d, box):
        """j's nearest image for d = x_j − x_i (3 values, m; compile time, on Taichi values):
        the bond vector (3 values, m) and the image's extra velocity (3 values, m/s), None
        where images do not move."""
        return self.wrap_axes(d, box), None

    def minimum_image(self, d, box):
        """The bond vector of d = x_j − x_i (3 values, m) at j's nearest image."""
        return self.image(d, box)[0]

    # ------------------------------------------------------------- builder hooks
    def step_begin(self, sim):
        """A Taichi function (t_new, dt) run once per step before the bonds, or None."""
        return None

    def particle_force(self, sim):
        """A Taichi function p -> (force, torque) added to every particle's kick, or None."""
        return None

    def reset(self, sim):
        pass

    def record(self, sim) -> dict:
        return {}

    def describe(self) -> str | None:
        """A line for :meth:`Simulation.describe_terms` before the force terms', or None."""
        return None
