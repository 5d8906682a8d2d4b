"""Every force term a scene can list (``tibpm.engine.terms.TERMS``) and every registered bond law
(``tibpm.laws.registry``) keeps the contract of its interface.

Facts checked, for each term on one small random bonded packing (squeezed by 2 % so that the
unbonded neighbours touch, half its bonds removed, a floor it rests on, random velocities and
spins), the term alone beside elastic bonds:
- it describes itself in a non-empty string, before and after the simulation is built;
- it records what it declares: ``record(sim)`` gives the declared names, each an
  (array, units, long name) triple of finite numbers, the same names and shapes at every sample;
- its share of the stable time step is a finite positive Δt where it has a stiffness (contacts,
  walls, the volumetric terms), None where it has none; the simulation's ``term_stable_dt`` is
  that share; a term with a linear stiffness of its own (bonds and term together) lowers the
  bonds' stable step, never raises it;
- it changes the motion of the sample (so the next comparison means something), and the serial
  step path gives the same positions, velocities and spins as the thread-pool path (atomic adds),
  to 1e-9 of the largest value (sums in another order).
For each law, with example parameters: it describes itself (a non-empty string naming it) and,
on two bonded particles, its ``stability_terms`` give a finite positive spring and a finite
non-negative dashpot and the stable Δt of :func:`tibpm.mechanics.stable_dt.critical_time_step`
is finite and positive, for each of its integrators. (The laws' serial and parallel step paths
are compared in test_step_paths.py, over every registered law.)

A term or law added without an entry in the tables below fails here until it has one.
Planted faults, kept as tests: a term whose ``record`` drops a declared name, a law whose
``describe`` returns "" and a term whose ``stable_dt`` is negative are each caught."""

import dataclasses
import math
from typing import Callable

import numpy as np
import pytest

from tibpm.engine import (BondBreakage, ContactMaterial, Contacts, Gravity, LocalDamping,
                          NodalVolume, Simulation, Volumetric, Wall, Walls)
from tibpm.engine.terms import TERMS, BondRenewal, FlowingNodalVolume, KernelStress, NodalVolumeLaw
from tibpm.laws import make_law
from tibpm.laws.base import INTEGRATORS
from tibpm.laws.registry import law_class, law_names
from tibpm.mechanics.stable_dt import critical_time_step
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

from factories import two_bonded_particles

STEPS = 40
DT = 2e-7                       # s, far below every term's and the bonds' stable step
RTOL_PATHS = 1e-9               # serial against pool: atomic sums in another order
BOND_LAW = ("elastic", {"k": 1.0e6})
SOFT = ContactMaterial(E=1e6, nu=0.3, restitution=0.5, friction=0.4)
STEEL = ContactMaterial(E=1e8, nu=0.3, restitution=0.7, friction=0.2)


@dataclasses.dataclass(frozen=True)
class TermExample:
    make: Callable[[], object]
    records: tuple[str, ...]            # the names its record declares
    limits_dt: bool                     # it has a stiffness, so a share of the stable step
    linear_stiffness: bool = False      # its share is the bonds' and its own together


TERM_EXAMPLES = {
    "gravity": TermExample(lambda: Gravity((0.0, 0.0, -9.81)), (), False),
    "contacts": TermExample(lambda: Contacts(SOFT),
                            ("neighbour_rebuilds", "neighbour_rebuild_seconds"), True),
    "walls": TermExample(lambda: Walls([Wall("plane", point=(0, 0, 0.3e-3), material=STEEL)],
                                       SOFT), ("wall_force", "wall_torque"), True),
    "local_damping": TermExample(lambda: LocalDamping(0.1), (), False),
    "bond_breakage": TermExample(lambda: BondBreakage(shear=2.0e3),
                                 ("broken_bonds", "bond_broken_time", "bond_broken_at"), False),
    "volumetric": TermExample(lambda: Volumetric(2.0e6), ("dilatation",), True, True),
    "nodal_volume": TermExample(lambda: NodalVolume(2.0e6), ("volume_ratio",), True, True),
    "flowing_nodal_volume": TermExample(lambda: FlowingNodalVolume(2.0e6, every=10),
                                        ("volume_ratio", "rebuilds", "rebuild_seconds"), True,
                                        True),
    "bond_renewal": TermExample(lambda: BondRenewal(stretch=0.01, every=10),
                                ("renewal_broken", "renewal_formed", "renewal_dropped", "renewal_short",
                                 "intact_bonds", "coordination", "bond_fabric", "bond_cube_sum",
                                 "closest_approach", "renewal_seconds"), False),
    "kernel_stress": TermExample(
        lambda: KernelStress([2.0e4, 1.0e4], [1e-3, np.inf], 2.0e5, 1.2e-3, (0.6e-3) ** 3,
                             mirrors=[((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), None)]),
        ("mirror_force", "volume_ratio"), True),
    "nodal_volume_law": TermExample(
        lambda: NodalVolumeLaw(make_law("maxwell", {"k": [2.0e6], "mu": [0.5], "k_e": 1.0e6})),
        ("volume_ratio", "node_pressure"), True, True),
}

LAW_EXAMPLES = {
    "elastic": {"k": 1.0e6},
    "maxwell": {"k": [1.0e6, 2.0e6], "mu": [1.0, 0.1], "k_e": 1.0e5},
    "burgers": {"k_m": 1.0e6, "mu_m": 10.0, "k_k": 5.0e5, "mu_k": 1.0},
    "kelvin_voigt": {"k": 1.0e6, "mu": 0.05},
}


# ----------------------------------------------------------------------------- the checks
def check_describes_itself(thing):
    text = thing.describe()
    assert isinstance(text, str) and text.strip(), f"{type(thing).__name__}.describe() = {text!r}"
    return text


def check_record(term, sim, declared, earlier=None):
    """The record's names are ``declared``, each (ndarray, units, long name) of finite numbers,
    with the shapes of ``earlier`` (a record of an earlier sample) where given."""
    rec = term.record(sim)
    assert isinstance(rec, dict), f"{term.name}: record gave {type(rec).__name__}"
    assert set(rec) == set(declared), f"{term.name} records {sorted(rec)}, declares {sorted(declared)}"
    for key, entry in rec.items():
        assert isinstance(entry, tuple) and len(entry) == 3, (term.name, key, entry)
        array, units, long_name = entry
        assert isinstance(array, np.ndarray), (term.name, key, type(array))
        assert np.all(np.isfinite(array)), (term.name, key)
        assert isinstance(units, str) and units, (term.name, key, units)
        assert isinstance(long_name, str) and long_name.strip(), (term.name, key, long_name)
        if earlier is not None:
            assert array.shape == earlier[key][0].shape, (term.name, key)
    return rec


def check_stable_dt(term, sim, example):
    share = term.stable_dt(sim)
    if not example.limits_dt:
        assert share is None, f"{term.name}: stable_dt = {share!r}, expected None (no stiffness)"
        assert sim.term_stable_dt() == math.inf
        return None
    assert share is not None and math.isfinite(share) and share > 0, (term.name, share)
    assert sim.term_stable_dt() == float(share)
    return float(share)


# ----------------------------------------------------------------------------- the sample
@pytest.fixture(scope="module")
def sample():
    size = np.array([0.0035, 0.003, 0.003])
    x, r, _ = random_packing(size, 0.45, 0.3e-3, 0.05e-3, seed=11)
    centre = size / 2
    x = centre + 0.98 * (x - centre)
    system = build_system(x, r, 1000.0, 1.1, np.array([np.zeros(3), size]))
    keep = np.arange(system.n_bonds) % 2 == 0
    system = dataclasses.replace(system, bond_i=system.bond_i[keep], bond_j=system.bond_j[keep],
                                 rest_length=system.rest_length[keep] / 0.98,
                                 bond_radius=system.bond_radius[keep])
    rng = np.random.default_rng(5)
    v0 = rng.normal(0.0, 0.05, (system.n_particles, 3))
    w0 = rng.normal(0.0, 50.0, (system.n_particles, 3))
    return system, v0, w0


def build(system, terms, serial_below=10 ** 9):
    return Simulation(system, make_law(*BOND_LAW), DT, alpha=0.4, moments=True, terms=terms,
                      serial_below=serial_below)


def run(sim, v0, w0, steps=STEPS):
    sim.v.from_numpy(v0)
    sim.w.from_numpy(w0)
    sim.step(steps)
    return {"x": sim.x.to_numpy() - sim.system.position, "v": sim.v.to_numpy(),
            "w": sim.w.to_numpy()}


@pytest.fixture(scope="module")
def bare(taichi, sample):
    """The motion with the bonds alone, and their stable step."""
    system, v0, w0 = sample
    sim = build(system, [])
    return run(sim, v0, w0), critical_time_step(system, sim.law, alpha=0.4, moments=True)


@pytest.fixture(scope="module")
def cache():
    return {}


def built_serially(name, sample, cache):
    """(term, sim after all the steps, the term's record after half of them, the state after
    all) on the serial path, built once a term for the module."""
    if name not in cache:
        system, v0, w0 = sample
        term = TERM_EXAMPLES[name].make()
        sim = build(system, [term])
        assert sim.serial
        sim.v.from_numpy(v0)
        sim.w.from_numpy(w0)
        sim.step(STEPS // 2)
        first = check_record(term, sim, TERM_EXAMPLES[name].records)
        sim.step(STEPS - STEPS // 2)
        cache[name] = (term, sim, first, {"x": sim.x.to_numpy() - system.position,
                                           "v": sim.v.to_numpy(), "w": sim.w.to_numpy()})
    return cache[name]


@pytest.fixture
def serial_run(taichi, sample, cache, request):
    return built_serially(request.param, sample, cache)


TERM_NAMES = sorted(TERMS)


# ----------------------------------------------------------------------------- terms
def test_every_term_and_law_has_an_example():
    assert set(TERMS) <= set(TERM_EXAMPLES), \
        f"add an example of {sorted(set(TERMS) - set(TERM_EXAMPLES))} to TERM_EXAMPLES"
    assert set(law_names()) <= set(LAW_EXAMPLES), \
        f"add example parameters of {sorted(set(law_names()) - set(LAW_EXAMPLES))} to LAW_EXAMPLES"
    for name in TERMS:
        assert isinstance(TERM_EXAMPLES[name].make(), TERMS[name]), name


@pytest.mark.parametrize("serial_run", TERM_NAMES, ids=TERM_NAMES, indirect=True)
def test_term_describes_itself(serial_run):
    term, _, _, _ = serial_run
    check_describes_itself(term)                                  # built into a simulation
    check_describes_itself(TERM_EXAMPLES[_name_of(term)].make())  # not yet built


@pytest.mark.parametrize("serial_run", TERM_NAMES, ids=TERM_NAMES, indirect=True)
def test_term_records_what_it_declares(serial_run):
    term, sim, first, _ = serial_run
    check_record(term, sim, TERM_EXAMPLES[_name_of(term)].records, earlier=first)


@pytest.mark.parametrize("serial_run", TERM_NAMES, ids=TERM_NAMES, indirect=True)
def test_term_stable_dt(serial_run, bare):
    term, sim, _, _ = serial_run
    example = TERM_EXAMPLES[_name_of(term)]
    share = check_stable_dt(term, sim, example)
    if example.linear_stiffness:
        bonds_alone = bare[1]
        assert share <= bonds_alone * (1 + 1e-9), (share, bonds_alone)


@pytest.mark.parametrize("serial_run", TERM_NAMES, ids=TERM_NAMES, indirect=True)
def test_term_acts_and_serial_equals_pool(serial_run, sample, bare):
    term, _, _, serial = serial_run
    system, v0, w0 = sample
    without = bare[0]
    moved = np.abs(serial["v"] - without["v"]).max()
    assert moved > 1e-6 * np.abs(without["v"]).max(), f"{term.name} does not act on the sample"
    pool_sim = build(system, [TERM_EXAMPLES[_name_of(term)].make()], serial_below=0)
    assert not pool_sim.serial
    pool = run(pool_sim, v0, w0)
    for key in ("x", "v", "w"):
        big = np.abs(serial[key]).max()
        assert np.abs(pool[key] - serial[key]).max() < RTOL_PATHS * big, (term.name, key)


def _name_of(term):
    return next(k for k, cls in TERMS.items() if type(term) is cls)


# ----------------------------------------------------------------------------- laws
LAW_NAMES = list(law_names())


@pytest.mark.parametrize("name", LAW_NAMES, ids=LAW_NAMES)
def test_law_describes_itself_and_has_a_stable_step(name):
    system = two_bonded_particles()
    integrators = [None] + [i for i in INTEGRATORS if _accepts(name, i)]
    for integrator in integrators:
        law = (make_law(name, LAW_EXAMPLES[name]) if integrator is None
               else make_law(name, LAW_EXAMPLES[name], integrator))
        assert name in check_describes_itself(law), law.describe()
        spring, dashpot = law.stability_terms(DT)
        assert math.isfinite(spring) and spring > 0, (name, integrator, spring)
        assert math.isfinite(dashpot) and dashpot >= 0, (name, integrator, dashpot)
        dt = critical_time_step(system, law)
        assert math.isfinite(dt) and dt > 0, (name, integrator, dt)


def _accepts(name, integrator):
    try:
        law_class(name)(LAW_EXAMPLES[name], integrator)
    except ValueError:
        return False
    return True


# ----------------------------------------------------------------------------- planted faults
def test_a_record_that_drops_a_declared_name_is_caught(taichi, sample, cache, monkeypatch):
    term, sim, first, _ = built_serially("walls", sample, cache)
    honest = type(term).record
    monkeypatch.setattr(type(term), "record",
                        lambda self, s: {k: v for k, v in honest(self, s).items()
                                         if k != "wall_torque"})
    with pytest.raises(AssertionError, match="wall_torque"):
        check_record(term, sim, TERM_EXAMPLES["walls"].records, earlier=first)


def test_a_law_that_describes_itself_with_nothing_is_caught(monkeypatch):
    law = make_law("maxwell", LAW_EXAMPLES["maxwell"])
    monkeypatch.setattr(type(law), "describe", lambda self: "")
    with pytest.raises(AssertionError, match="describe"):
        check_describes_itself(law)


def test_a_negative_stable_step_is_caught(taichi, sample, cache, monkeypatch):
    term, sim, _, _ = built_serially("contacts", sample, cache)
    monkeypatch.setattr(type(term), "stable_dt", lambda self, s: -1e-7)
    with pytest.raises(AssertionError):
        check_stable_dt(term, sim, TERM_EXAMPLES["contacts"])
