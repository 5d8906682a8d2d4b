"""fields.Uploader writes what from_numpy writes, field by field, in one launch."""

import numpy as np
import pytest


def test_uploader_matches_from_numpy(taichi):
    import taichi as ti

    from tibpm.engine.fields import Uploader
    from tibpm.engine.layout import BondStorage

    rng = np.random.default_rng(3)
    vec = ti.Vector.field(3, ti.f64, 5)
    ints = ti.field(ti.i32, 7)
    table = ti.field(ti.f64, (4, 3))
    pairs = ti.Vector.field(2, ti.i32, 3)
    blocks = BondStorage(11, True).block_field(ti.f64, 4)   # 8-bond blocks, padded to 16
    values = [rng.standard_normal((5, 3)), np.arange(7, dtype=np.int32) - 3,
              rng.standard_normal((4, 3)), np.array([[1, 2], [3, -4], [2**30, -2**31]], np.int32),
              BondStorage(11, True).padded(blocks, rng.standard_normal((11, 4)))]
    fields = [vec, ints, table, pairs, blocks]
    up = Uploader(fields)
    up.load(values)
    for fld, v in zip(fields, values):
        assert np.array_equal(fld.to_numpy(), v)
    again = [v * 2 for v in values]
    up.load(again)   # the kernel built once, launched again
    for fld, v in zip(fields, again):
        assert np.array_equal(fld.to_numpy(), v)
    with pytest.raises(ValueError, match="shape"):
        up.load([values[0][:2]] + values[1:])
    with pytest.raises(TypeError, match="matrix"):
        Uploader([ti.Matrix.field(2, 2, ti.f64, 3)])
