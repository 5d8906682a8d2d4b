"""Checkpoints: a run of N steps equals N/2 steps, a checkpoint, a fresh Simulation loaded from
it and N/2 more, bit for bit (the serial path), with bonds that break, particle contacts, a wall
and gravity, for an elastic and a Maxwell bond law (the latter with the nodal-volume bulk law, a
term with a history of its own); and bad checkpoints are refused by name.

Planted fault, once: restore() left the tangential channel of the bond history as built (zero)
and the comparison failed at the first step after the load; the test keeps that check
(a channel zeroed after the load must change the result)."""

import json
import zipfile

import numpy as np
import pytest

from tibpm.engine import (BondBreakage, ContactMaterial, Contacts, Gravity, NodalVolumeLaw,
                          Simulation, Wall, Walls)
from tibpm.engine.checkpoint import FORMAT_VERSION, CheckpointError, walk
from tibpm.laws import make_law
from tibpm.mechanics.stable_dt import critical_time_step
from tibpm.sample.system import build_system

R = 0.5e-3  # m
MAT = ContactMaterial(E=1e7, nu=0.3, restitution=0.5, friction=0.5)
LAWS = {"elastic": ("elastic", {"k": 1e6}),
        "maxwell": ("maxwell", {"k": [1e6, 2e6], "mu": [1.0, 0.1], "k_e": 1e5})}


def two_blocks():
    """Two 2×2×2 bonded blocks, one resting on the plane z = 0, the other 0.15 r above it (unbonded)."""
    cube = np.array([[i, j, k] for i in range(2) for j in range(2) for k in range(2)], float)
    below = cube * 2 * R + R
    above = cube * 2 * R + [1.3 * R, R, 5.15 * R]
    box = np.array([[-5e-3] * 3, [5e-3] * 3])
    return build_system(np.vstack([below, above]), np.full(16, R), 1000.0, 1.05, box)


def build(law_name):
    """The Simulation under a strong gravity (2000 m/s², to keep the contacts closed), the
    lower block sliding at 0.1 m/s along x, the upper one thrown at (0.3, 0, −0.5) m/s."""
    law = make_law(*LAWS[law_name])
    terms = [Gravity((0.0, 0.0, -2000.0)), BondBreakage(strain=0.002), Contacts(MAT),
             Walls([Wall("plane", material=MAT)], MAT)]
    if law_name == "maxwell":
        terms.append(NodalVolumeLaw(make_law("maxwell", {"k": [1e6], "mu": [0.1], "k_e": 1e5})))
    sim = Simulation(two_blocks(), law, 1e-7, terms=terms, moments=True)
    bonds_dt = critical_time_step(sim.system, law, moments=True)
    sim.set_dt(0.3 * min(bonds_dt, sim.term_stable_dt()))
    v = np.zeros((16, 3))
    v[:8] = (0.1, 0.0, 0.0)
    v[8:] = (0.3, 0.0, -0.5)
    sim.v.from_numpy(v)
    return sim


def state_of(sim) -> dict:
    return {key: fld.to_numpy() for key, fld in walk(sim)[0].items()}


def differing(a: dict, b: dict) -> list:
    return [key for key in a if not np.array_equal(a[key], b[key])]


@pytest.mark.parametrize("law_name", ["elastic", "maxwell"])
def test_resumed_run_is_bit_identical(taichi, tmp_path, law_name):
    half = 300
    first = build(law_name)
    first.step(half)
    middle = state_of(first)
    path = first.save(tmp_path / "run.checkpoint.npz", extra={"phase": "middle"})
    first.step(half)
    reference = state_of(first)
    assert first.terms[1].count[None] > 0, "no bond broke: the test would not see broken flags"
    for state in (middle, reference):
        assert np.any(state["terms.2.neighbours.hist"] != 0), "no contact history"
        assert np.any(state["terms.3.hist"] != 0), "no wall contact history"

    resumed = Simulation.load(path, two_blocks(), make_law(*LAWS[law_name]), 1e-7,
                              terms=build(law_name).terms, moments=True)
    assert resumed.step_count == half and resumed.time == pytest.approx(half * first.dt, rel=1e-12, abs=0)
    resumed.step(half)
    assert resumed.time == first.time and resumed.step_count == first.step_count
    assert differing(reference, state_of(resumed)) == []
    assert (resumed.terms[2].neighbours.rebuilds == first.terms[2].neighbours.rebuilds)

    # the test sees a history channel that is not restored
    meta = resumed.restore(path)
    assert meta["extra"] == {"phase": "middle"} and meta["step"] == half
    hist = resumed.hist.to_numpy()
    hist[:, resumed.layout.tangential:resumed.layout.tangential + 2 * resumed.layout.hpc] = 0.0
    resumed.hist.from_numpy(hist)
    resumed.step(half)
    assert "hist" in differing(reference, state_of(resumed))


def test_bad_checkpoints_are_refused_by_name(taichi, tmp_path):
    sim = Simulation(two_blocks(), make_law("elastic", {"k": 1e6}), 1e-7)
    good = sim.save(tmp_path / "good.npz")
    data = good.read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError, match="truncated or corrupt"):
        sim.restore(truncated)

    with np.load(good) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"]))
    meta["format_version"] = FORMAT_VERSION + 1
    arrays["meta"] = np.array(json.dumps(meta))
    other = tmp_path / "other.npz"
    np.savez(other, **arrays)
    with pytest.raises(CheckpointError, match=f"format version {FORMAT_VERSION + 1}"):
        sim.restore(other)

    with pytest.raises(CheckpointError, match="is of another sample"):
        build("elastic").restore(good)
    assert zipfile.is_zipfile(good) and not (tmp_path / "good.npz.part").exists()


#: the threaded CPU paths: two with a fixed order of the force sums, one without
THREADED = {"domains": dict(serial_below=0),
            "gather, pool": dict(serial_below=0, accumulate="gather", spin=False),
            "atomic adds, pool": dict(serial_below=0, accumulate="atomic", spin=False)}


@pytest.mark.skipif(not __import__("os").environ.get("TIBPM_SLOW"),
                    reason="six simulations compiled, ~4 min on 2 shared cores: set TIBPM_SLOW=1")
@pytest.mark.parametrize("path_name", list(THREADED))
def test_resume_on_the_threaded_paths(taichi, tmp_path, path_name):
    """A 1022-bond random packing (Burgers law, all four components, a prescribed plate),
    200 steps on a threaded path against 100, a checkpoint, a fresh Simulation loaded from it
    and 100 more. The domains and gather paths sum each particle's forces in a fixed order
    (a thread owns a domain's particles; a CSR list of a particle's bonds): the resumed run is
    bit-identical. Atomic adds follow the threads' order, so only rounding is asked (1e-12 of
    each field's largest value; measured on 2 threads: bit-identical, the concurrent adds to
    one particle being rare).

    Planted fault, once: restore() left the spins as built; the domains case failed on
    ``particles.x`` and five more fields."""
    from tibpm.engine import Motion
    from tibpm.sample.packing import random_packing

    size = np.array([0.0061, 0.004, 0.004])
    x, r, _ = random_packing(size, 0.45, 0.3e-3, 0.05e-3, seed=11,
                             periodic=(True, False, False))
    group = (x[:, 2] > size[2] - 0.6e-3).astype(np.int32)
    system = build_system(x, r, 1000.0, 1.1, np.array([[0.0, 0.0, 0.0], size]),
                          periodic=(True, False, False), group=group)
    rng = np.random.default_rng(5)
    v0, w0 = (rng.normal(0.0, s, (system.n_particles, 3)) for s in (0.01, 10.0))

    def law():
        return make_law("burgers", {"k_m": 1.0e6, "mu_m": 50.0, "k_k": 2.0e6, "mu_k": 5.0})

    kwargs = dict(alpha=0.4, tangential=True, moments=True,
                  motions={1: Motion(amplitude=(2e-6, 0.0, 1e-6), omega=2000.0)},
                  **THREADED[path_name])
    first = Simulation(system, law(), 2e-7, **kwargs)
    assert not first.serial and system.n_bonds > 1000
    first.v.from_numpy(v0)
    first.w.from_numpy(w0)
    first.step(100)
    checkpoint = first.save(tmp_path / "run.checkpoint.npz")
    first.step(100)
    reference = state_of(first)
    resumed = Simulation.load(checkpoint, system, law(), 2e-7, **kwargs)
    resumed.step(100)
    got = state_of(resumed)
    if path_name.startswith("atomic"):
        for key, want in reference.items():
            scale = np.abs(want).max()
            assert np.abs(got[key] - want).max() <= 1e-12 * scale, key
    else:
        assert differing(reference, got) == []
