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

    def field(self, dtype, shape=(), n: int | None = None):
        """A scalar field (n None) or an n-vector field of ``shape`` (int or tuple; () a
        0-d field), placed in this group's tree."""
        f = ti.field(dtype) if n is None else ti.Vector.field(n, dtype)
        shape = (shape,) if isinstance(shape, int) else tuple(shape)
        if shape:
            self.builder.dense(ti.axes(*range(len(shape))), shape).place(f)
        else:
            self.builder.place(f)
        return f

    def finalize(self):
        """Allocate the tree (before any field of the group is read or written)."""
        return self.builder.finalize()
