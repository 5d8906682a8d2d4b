"""The static solve between rigid frictionless walls (``walled_response``: the closed cup, the
slab between a bottom and a plate, a column between two side walls) and the layer-corrected
factor built on it.

Facts checked:
- the simple cubic lattice (area-matched bonds, any α) has σ/ε = C11 = 1 in every walled
  geometry (each column along the load is a chain of bonds; the lateral bonds carry nothing):
  to 1e-10, with no side force (ν = 0);
- a random packing in the cup: the energy's σ/ε equals the plate's summed contact force over
  the area and the bottom's (force balance), to 1e-9; every contact kept pushes, and the
  contacts that would pull (measured: 30 of 84 particles' contacts on the side walls let go)
  are released (planted once: without the release the held contacts include pulling ones);
- layer_corrected_factor = factor (1 + ℓ_e/H + ℓ_s P/A), bad lengths named.
"""

import numpy as np
import pytest

from tibpm.mechanics.linear_prediction import layer_corrected_factor
from tibpm.mechanics.network_solver import walled_response
from tibpm.sample.packing import cubic_lattice, random_packing
from tibpm.sample.system import build_system

R = 0.375e-3   # m


def _system(x, r, box, periodic, lam=1.05):
    return build_system(x, r, 1000.0, lam, box, periodic)


@pytest.mark.parametrize("periodic", [(False, False, False), (True, True, False),
                                      (False, True, True)])
@pytest.mark.parametrize("alpha", [1.0, 0.3])
def test_cubic_lattice_walled_is_c11_in_every_geometry(periodic, alpha):
    x, r, box = cubic_lattice((4, 4, 5), R)
    system = _system(x, r, box, periodic)
    lo, hi = (x - r[:, None]).min(0), (x + r[:, None]).max(0)
    walls = [a for a in range(3) if not periodic[a]]
    res = walled_response(system, walls, lo, hi, 2, alpha=alpha)
    assert abs(res.modulus - 1.0) < 1e-10, res.modulus
    assert abs(res.side_force) < 1e-10
    assert res.released == 0


def test_random_cup_energy_equals_the_contact_forces_and_no_wall_pulls():
    x, r, box = random_packing([3e-3, 3e-3, 3.75e-3], 0.55, R, seed=0)
    system = _system(x, r, box, (False, False, False), lam=1.2)
    lo, hi = (x - r[:, None]).min(0), (x + r[:, None]).max(0)
    res = walled_response(system, (0, 1, 2), lo, hi, 2)
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    plate = res.contact_force[res.contact_wall == 5].sum() / area
    bottom = res.contact_force[res.contact_wall == 4].sum() / area
    assert abs(plate / res.modulus - 1) < 1e-9, (plate, res.modulus)
    assert abs(bottom / res.modulus - 1) < 1e-9, (bottom, res.modulus)
    assert res.contact_force.min() >= -1e-9 * res.contact_force.max()
    assert res.released > 0
    assert res.side_force > 0          # ν > 0: the packing presses on the side walls


def test_layer_corrected_factor_adds_the_layers_fractions():
    h, w = 9e-3, 8e-3
    got = layer_corrected_factor(1.3, h, w * w, 4 * w, 0.5e-3, 0.1e-3)
    assert abs(got - 1.3 * (1 + 0.5 / 9 + 0.1 * 4 / 8)) < 1e-12
    with pytest.raises(ValueError, match="height = 0"):
        layer_corrected_factor(1.3, 0.0, 1.0, 1.0, 0.0)
