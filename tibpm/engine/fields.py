"""Fields allocated together in one Taichi SNode tree.

Every field created after the first kernel launch is a tree of its own, and Taichi 1.7 on a
CPU crashes (segmentation fault) past 512 trees in a process (measured: 500 fields made one by
one after a launch run, 520 crash). A term that allocates many fields puts them in a
:class:`FieldGroup`, one tree for all of them.
"""

import numpy as np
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


class Uploader:
    """Numpy arrays into given Taichi fields (f64 or i32, scalar or vector) in one launch of one
    kernel, built at the first :meth:`load`: what ``fld.from_numpy(values)`` does to each, in
    place of a template kernel compiled (or loaded from Taichi's offline cache) per field at
    its first ``from_numpy`` or ``fill`` (about 15 ms each). The values travel in one f64
    buffer, exact for f64 and i32."""

    def __init__(self, fields):
        self.fields = list(fields)
        for fld in self.fields:
            if fld.dtype not in (ti.f64, ti.i32):
                raise TypeError(f"Uploader: a {fld.dtype} field (f64 or i32 only)")
            if hasattr(fld, "m") and fld.m != 1:
                raise TypeError("Uploader: a matrix field (scalar and vector fields only)")
        self.shapes = [tuple(fld.shape) + ((fld.n,) if _is_vector(fld) else ())
                       for fld in self.fields]
        self._kernel = None

    def load(self, arrays):
        """Write ``arrays`` (each shaped as its field's ``to_numpy()``) into the fields."""
        arrays = [np.asarray(a) for a in arrays]
        for a, shape in zip(arrays, self.shapes, strict=True):
            if a.shape != shape:
                raise ValueError(f"Uploader: values of shape {a.shape} for a field of {shape}")
        if self._kernel is None:
            self._kernel = self._build()
        self._kernel(np.concatenate([a.astype(np.float64).ravel() for a in arrays]
                                    or [np.zeros(1)]))

    def _build(self):
        specs, offset = [], 0
        for fld, shape in zip(self.fields, self.shapes):
            specs.append((fld, offset, shape))
            offset += int(np.prod(shape))

        @ti.func
        def put(fld: ti.template(), base, shape: ti.template(), buf: ti.template()):
            vector = ti.static(_is_vector(fld))
            dims = ti.static(shape[:-1] if vector else shape)
            width = ti.static(shape[-1] if vector else 1)
            for I in ti.grouped(ti.ndrange(*dims)):
                flat = 0
                for a in ti.static(range(len(dims))):
                    flat = flat * dims[a] + I[a]
                at = base + flat * width
                if ti.static(vector):
                    for c in ti.static(range(width)):
                        fld[I][c] = ti.cast(buf[at + c], fld.dtype)
                else:
                    fld[I] = ti.cast(buf[at], fld.dtype)

        @ti.kernel
        def upload(buf: ti.types.ndarray(dtype=ti.f64, ndim=1)):
            for m in ti.static(range(len(specs))):
                put(specs[m][0], specs[m][1], specs[m][2], buf)

        return upload


def _is_vector(fld) -> bool:
    return hasattr(fld, "n") and hasattr(fld, "m")
