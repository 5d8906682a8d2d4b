"""Fields allocated together in one Taichi SNode tree.

Every field created after the first kernel launch is a tree of its own, and Taichi 1.7 on a
CPU crashes (segmentation fault) past 512 trees in a process (measured: 500 fields made one by
one after a launch run, 520 crash). A term that allocates many fields puts them in a
:class:`FieldGroup`, one tree for all of them.
"""

import taichi as ti


class FieldGroup:
    def __init__(self):
        self.builder = ti.FieldsBuilder()

    def field(self, dtype, shape=(), n: int | tuple | None = None):
        """A scalar field (n None), an n-vector field (n an int) or an (r, c) matrix field (n a
        pair) of ``shape`` (int or tuple; () a 0-d field), placed in this group's tree."""
        if n is None:
            f = ti.field(dtype)
        elif isinstance(n, tuple):
            f = ti.Matrix.field(n[0], n[1], dtype)
        else:
            f = ti.Vector.field(n, dtype)
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if shape:
            self.builder.dense(ti.axes(*range(len(shape))), shape).place(f)
        else:
            self.builder.place(f)
        return f

    def finalize(self):
        """Allocate the tree (before any field of the group is read or written)."""
        return self.builder.finalize()
