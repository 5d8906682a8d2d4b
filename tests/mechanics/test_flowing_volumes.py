"""The rule that carries reference volumes across a re-tessellation."""

import numpy as np
import pytest

from tibpm.mechanics.flowing_volumes import carried_reference_volumes


def test_each_particle_keeps_its_dilatation_and_the_sample_its_reference_volume():
    """Planted fault, seen to fail: v0' = v' (the dilatation dropped)."""
    rng = np.random.default_rng(3)
    v0 = rng.uniform(1.0, 2.0, 50)
    j = rng.uniform(0.95, 1.05, 50)
    v_new = rng.uniform(0.5, 3.0, 50)
    carried = carried_reference_volumes(j * v0, v0, v_new)
    assert carried.sum() == pytest.approx(v0.sum(), rel=1e-14)
    ratio = v_new / carried / j   # each J' over J: one common factor
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-13)
    assert carried_reference_volumes(j * v0, v0, v_new, total=7.0).sum() == pytest.approx(7.0, rel=1e-12)


def test_a_node_volume_of_zero_is_named():
    with pytest.raises(ValueError, match="1 particles"):
        carried_reference_volumes([1.0, 0.0], [1.0, 1.0], [1.0, 1.0])
