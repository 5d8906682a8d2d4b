"""The step kernel's code paths give the same motion.

Small samples step serially on one thread (``serial_below``), which is where the physics tests
run; large ones on a CPU take the domains step (tibpm/engine/step_paths/domain_plan.py: domains
of bonds on all threads, forces added straight into the particles, halo particles after a
barrier), or with
``accumulate="gather"`` per-bond buffers, on the thread pool or in one launch with spin barriers
("spin threads"); GPUs add atomically. Bonds go in batches (side by side in SIMD lanes for short
histories). Each path is compared with the serial one on the same sample: random radii, a
periodic axis, a prescribed oscillating plate, random initial velocities and spins, all four
force components, a bond count that leaves a partial batch.
"""

import numpy as np
import pytest

from tibpm.laws import make_law
from tibpm.engine import Motion, Simulation, Tuning
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

STEPS = 40
#: agreement asked of the parallel paths: they run the same bond code and sum the same terms
#: in another order, so they differ by rounding only
RTOL = 1e-12
#: the displacement x - x_0 (a small difference of two positions) is asked to 1e-11 of its
#: largest value; the position itself (the state) then agrees to about 1e-16
RTOL_DISPLACEMENT = 1e-11

LAWS = {
    "elastic": {"k": 1.0e6},  # short history: the SIMD-lanes bond code
    "burgers": {"k_m": 1.0e6, "mu_m": 50.0, "k_k": 2.0e6, "mu_k": 5.0},  # batches of 8
}


@pytest.fixture(scope="module")
def sample():
    size = np.array([0.0061, 0.004, 0.004])
    x, r, _ = random_packing(size, 0.45, 0.3e-3, 0.05e-3, seed=11, periodic=(True, False, False))
    box = np.array([[0.0, 0.0, 0.0], size])
    group = (x[:, 2] > size[2] - 0.6e-3).astype(np.int32)  # a top plate, group 1
    system = build_system(x, r, 1000.0, 1.1, box, periodic=(True, False, False), group=group)
    rng = np.random.default_rng(5)
    v0 = rng.normal(0.0, 0.01, (system.n_particles, 3))
    w0 = rng.normal(0.0, 10.0, (system.n_particles, 3))
    return system, v0, w0


def run(system, v0, w0, law_name, **kw):
    law = make_law(law_name, LAWS[law_name])
    plate = Motion(amplitude=(2e-6, 0.0, 1e-6), omega=2000.0)
    sim = Simulation(system, law, 2e-7, alpha=0.4, tangential=True, moments=True,
                     motions={1: plate}, **kw)
    sim.v.from_numpy(v0)
    sim.w.from_numpy(w0)
    sim.step(STEPS // 2)
    sim.step(STEPS - STEPS // 2)
    return sim, {"x": sim.x.to_numpy() - system.position, "v": sim.v.to_numpy(),
                 "w": sim.w.to_numpy(), "f": sim.state()["force"],
                 "plate": sim.group_forces()[1]}


@pytest.mark.parametrize("law_name", list(LAWS))
def test_parallel_paths_match_the_serial_one(taichi, sample, law_name):
    system, v0, w0 = sample
    assert system.n_bonds > 1000 and system.n_bonds % 8 != 0
    _, ref = run(system, v0, w0, law_name, serial_below=10 ** 9)
    assert np.abs(ref["f"]).max() > 0.0
    paths = {"domains": dict(serial_below=0),
             "domains, 6 of them": dict(serial_below=0, accumulate="domains"),
             "gather, pool": dict(serial_below=0, accumulate="gather", spin=False),
             "gather, spin threads": dict(serial_below=0, accumulate="gather", spin=True)}
    if law_name == "elastic":
        # the GPU defaults, on the CPU: atomic adds, history slot-major
        paths["atomic adds"] = dict(serial_below=0, spin=False, accumulate="atomic",
                                    hist_layout="channel")
    for name, kw in paths.items():
        many = name == "domains, 6 of them"  # chunks of 64 bonds, 6 domains: halo particles
        if many:
            kw = dict(kw, tuning=Tuning(domain_count=6, domain_chunk=64))
        sim, got = run(system, v0, w0, law_name, **kw)
        if name.startswith("domains"):
            assert sim.accumulate == "domains" and sim.spin_ok
            if many:
                plan = sim.domain_plan
                assert plan.n_domains == 6 and len(plan.halo) > 0 and plan.n_slots > 0
        if name == "gather, pool" and law_name == "elastic":
            assert sim.simd == 8 and sim.hist_layout == "block"
        for key, want in ref.items():
            scale = np.abs(want).max()
            err = np.abs(got[key] - want).max()
            assert err <= (RTOL_DISPLACEMENT if key == "x" else RTOL) * scale, f"{name}, {key}: max error {err:.3g} of {scale:.3g}"


def test_path_choice_takes_the_faster_and_retimes_the_other():
    """Spin threads or pool per call: both timed first, then the faster one, the other every
    ``explore`` calls (so a load that comes or goes is noticed)."""
    from tibpm.engine.step_paths.choice import PathTimer

    timer = PathTimer(explore=32)
    assert timer.choose() == "spin"
    timer.cost["spin"] = 2e-3
    assert timer.choose() == "pool"
    timer.cost["pool"] = 1e-3
    picks = [timer.choose() for _ in range(4 * 32)]
    assert picks.count("spin") == 4 and picks.count("pool") == len(picks) - 4
    timer.cost["pool"] = 3e-3
    assert timer.choose() == "spin"


def check_plan(plan, bond_i, bond_j, n_particles):
    """The domain plan's promises, checked by brute force."""
    nb, chunk = len(bond_i), plan.chunk
    dom_of_chunk = np.repeat(np.arange(plan.n_domains), np.diff(plan.domain_chunks))
    assert len(dom_of_chunk) == plan.n_chunks
    bond_dom = dom_of_chunk[np.arange(nb) // chunk]
    done_chunk = np.repeat(np.arange(plan.n_chunks), np.diff(plan.done_start))
    # every particle advanced exactly once: after a chunk, or as a halo particle
    assert sorted(np.concatenate([plan.done, plan.halo]).tolist()) == list(range(n_particles))
    bonds_of = [[] for _ in range(n_particles)]
    for b, (i, j) in enumerate(zip(bond_i, bond_j)):
        bonds_of[i].append(b)
        bonds_of[j].append(b)
    for p, k in zip(plan.done, done_chunk):
        # a particle advanced after chunk k: all its bonds in k's domain, in chunks <= k
        for b in bonds_of[p]:
            assert bond_dom[b] == dom_of_chunk[k] and b // chunk <= k
            assert plan.cross_code[b] < 0 or -1 in plan.cross_slots[plan.cross_code[b]]
    slots = {}
    for b in np.flatnonzero(plan.cross_code >= 0):
        for end, s in zip((bond_i[b], bond_j[b]), plan.cross_slots[plan.cross_code[b]]):
            if s >= 0:
                slots[s] = end
    assert sorted(slots) == list(range(plan.n_slots))
    for e, p in enumerate(plan.halo):
        mine = range(plan.halo_start[e], plan.halo_start[e + 1])
        assert len(mine) > 0 and all(slots[s] == p for s in mine)
        # its direct bonds lie in one domain, the domain of its last bond
        direct = [b for b in bonds_of[p]
                  if plan.cross_code[b] < 0
                  or plan.cross_slots[plan.cross_code[b]][0 if bond_i[b] == p else 1] < 0]
        assert {bond_dom[b] for b in direct} <= {bond_dom[max(bonds_of[p])]}
        assert len(direct) + len(mine) == len(bonds_of[p])


@pytest.mark.parametrize("order", ["sorted", "shuffled"])
def test_domain_plan_keeps_its_promises(order):
    from tibpm.engine.step_paths.domain_plan import choose_plan, plan_domains

    rng = np.random.default_rng(3)
    n = 700
    i = rng.integers(0, n - 1, 3000)
    j = np.minimum(n - 1, i + 1 + rng.integers(0, 40, 3000))
    j[:20] = rng.integers(0, n, 20)  # a few long bonds (a periodic wrap)
    j[:20][j[:20] == i[:20]] = (i[:20][j[:20] == i[:20]] + 1) % n
    if order == "sorted":
        k = np.argsort(np.minimum(i, j), kind="stable")
        i, j = i[k], j[k]
    for domains in (1, 3, 5):
        plan = plan_domains(i, j, n + 5, domains, chunk=64)  # 5 bondless particles
        assert plan.n_domains == domains
        check_plan(plan, i, j, n + 5)
    plan = choose_plan(i, j, n, threads=2, chunk=64)
    check_plan(plan, i, j, n)
    if order == "sorted":
        assert plan.n_domains >= 2 and plan.halo_fraction(n) <= 0.1
    with pytest.raises(ValueError, match="chunk = 60"):
        plan_domains(i, j, n, 2, chunk=60)


def test_unordered_particles_take_the_gather_step(taichi, sample):
    """A sample numbered at random (bonded particles far apart in index) would leave most
    particles in the domains' halo: by default it takes the gather step; asked for, the domains
    step."""
    system, _, _ = sample
    from tibpm.sample.system import build_system

    rng = np.random.default_rng(2)
    perm = rng.permutation(system.n_particles)
    box = np.array([np.zeros(3), system.box_size])
    shuffled = build_system(system.position[perm], system.radius[perm], 1000.0, 1.1, box,
                            periodic=tuple(system.periodic))
    law = make_law("elastic", LAWS["elastic"])
    tuning = Tuning(domain_chunk=64)  # several domains on this small sample
    default = Simulation(shuffled, law, 2e-7, serial_below=0, tuning=tuning)
    asked = Simulation(shuffled, law, 2e-7, serial_below=0, accumulate="domains", tuning=tuning)
    ordered = Simulation(system, law, 2e-7, serial_below=0, tuning=tuning)
    assert default.accumulate == "gather" and default.domain_plan is None
    assert asked.accumulate == "domains"
    assert asked.domain_plan.halo_fraction(shuffled.n_particles) > tuning.domain_max_halo
    assert ordered.accumulate == "domains"
    assert ordered.domain_plan.halo_fraction(system.n_particles) <= tuning.domain_max_halo
