"""The nodal-volume term's bulk response, against its analytic answers in a periodic
cell under an oscillatory volumetric strain ε₀ sin ωt (every node's dilatation 3ε, affine on
the cubic lattice): the cell's bulk modulus K*_cell = (tr σ/3)/(3ε) is the bonds' bulk factor
(the static oracle) × G*_law(ω) plus

- K, real, for the default elastic term: the bulk response is elastic as set (its loss part
  unchanged by the term);
- K*_bulk(ω), the bulk law's own complex modulus, with a [volumetric_law];

each within a few times the error measured at 100 rad/s (4.7e-5 of K in K′ and 4.3e-5 in K″
for the elastic term, 2.0e-4 for the law; bounds 2e-4, 1.5e-4, 6e-4; results/bulk_response.md);
the sine fit's residual share below 1e-4 (measured 2.0e-5). The bulk law ``elastic`` reproduces the elastic term step for step;
serial = pool with a bulk law; a Kelvin–Voigt bulk law and the section's misuses are refused
by name."""

import numpy as np
import pytest
from term_checks import assert_serial_and_pool_agree

from tibpm.engine import NodalVolume, NodalVolumeLaw, Simulation
from tibpm.laws import make_law
from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import build as common
from tibpm.scenes import periodic_cell as pc
from factories import periodic_random

BULK_LAW = {"k": [2.0e5], "mu": [2.0e3], "k_e": 1.0e5}   # Pa, Pa·s: τ = 10 ms
K_ELASTIC = 1.0e5                                         # Pa
OMEGA = 100.0                                             # rad/s: ωτ = 1, the law's largest loss


def _bulk_response(extra, omega=OMEGA):
    """(K*_cell − oracle bulk factor × G*_law) of a 3³ cubic periodic cell with material 1's
    bonds and the overrides ``extra`` (Pa, complex), and the fit's relative residual."""
    scene = load_scene("periodic_cell", [("packing.cells", [3, 3, 3]),
                                         ("run.mode", "oscillatory"), ("run.periods", 2.0)]
                       + extra)
    res = pc.oscillatory_bulk_modulus(scene, omega)
    return res["bulk_modulus"] - res["bonds"], res["residual"]


def test_elastic_term_adds_k_and_no_loss(taichi):
    added, resid = _bulk_response([("volumetric.bulk_modulus", K_ELASTIC)])
    assert abs(added.real / K_ELASTIC - 1) < 2e-4, added
    assert abs(added.imag) < 1.5e-4 * K_ELASTIC, added      # elastic as set
    assert resid < 1e-4


def test_bulk_law_adds_its_own_complex_modulus(taichi):
    extra = [("volumetric.kind", "nodal"), ("volumetric_law.name", "maxwell")]
    extra += [(f"volumetric_law.{k}", v) for k, v in BULK_LAW.items()]
    added, resid = _bulk_response(extra)
    expected = make_law("maxwell", BULK_LAW).complex_modulus(OMEGA)
    assert abs(added - expected) < 6e-4 * abs(expected), (added, expected)
    assert resid < 1e-4


def test_elastic_bulk_law_is_the_elastic_term(taichi):
    """300 steps from random velocities with NodalVolumeLaw(elastic K) and NodalVolume(K):
    positions to 1e-10 of the largest displacement (the law sums increments of θ)."""
    system = periodic_random(seed=7)
    law = make_law("maxwell", {"k": [1e6], "mu": [1.0], "k_e": 1e5})
    rng = np.random.default_rng(3)
    v0 = rng.normal(0.0, 0.01, (system.n_particles, 3))
    out = []
    for term in (NodalVolume(2e7), NodalVolumeLaw(make_law("elastic", {"k": 2e7}))):
        sim = Simulation(system, law, 2e-7, terms=[term])
        sim.v.from_numpy(v0)
        sim.step(300)
        out.append(sim.x.to_numpy() - system.position)
    scale = np.abs(out[0]).max()
    assert scale > 0 and np.abs(out[0] - out[1]).max() < 1e-10 * scale


def test_serial_and_pool_paths_agree_with_a_bulk_law(taichi):
    assert_serial_and_pool_agree(periodic_random(seed=7),
                                 lambda: NodalVolumeLaw(make_law("maxwell", {
                                     "k": [2e7], "mu": [20.0], "k_e": 1e7})))


def test_refused_bulk_laws_and_sections():
    with pytest.raises(ValueError, match="free dashpot"):
        NodalVolumeLaw(make_law("kelvin_voigt", {"k": 1e5, "mu": 10.0}))
    base = [("run.mode", "oscillatory"), ("volumetric_law.name", "maxwell"),
            ("volumetric_law.k", [1e5]), ("volumetric_law.mu", [10.0])]
    for extra, match in (([("volumetric.kind", "bonds")], "needs volumetric.kind = 'nodal'"),
                         ([("volumetric.bulk_modulus", 1e5)], "volumetric.bulk_modulus"),
                         ([], "needs a \\[volumetric\\] section")):
        with pytest.raises(SceneError, match=match):   # refused at load, before any work
            scene = load_scene("periodic_cell", base + extra)
            common.volumetric_term(scene, pc.build_cell_system(scene), pc.K_REF,
                                   common.bond_flags(scene))
    from tibpm.scenes import cup as process

    cup = load_scene("extrusion", [("volumetric.kind", "nodal")] + base[1:])
    with pytest.raises(SceneError, match="cup scenes take an elastic K"):
        process.cup_volumetric(cup, 1.0)
    with pytest.raises(SceneError, match="volumetric_law.name = 'nope'"):
        load_scene("periodic_cell", [("volumetric_law.name", "nope")])
    with pytest.raises(SceneError, match="volumetric_law"):
        load_scene("periodic_cell", base[1:2] + [("volumetric_law.k", [-1.0]),
                                                 ("volumetric_law.mu", [1.0])])
