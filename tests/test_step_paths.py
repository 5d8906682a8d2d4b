"""The step kernel's code paths give the same motion (issue 7).

Small samples step serially on one thread (``serial_below``), which is where the physics tests
run; large ones take the thread pool with bonds in batches (side by side in SIMD lanes for short
histories), below ``TUNING["lanes_below"]`` bonds one launch per call with spin barriers, and on
GPUs atomic adds. Each path is compared with the serial one on the same sample: random radii,
a periodic axis, a prescribed oscillating plate, random initial velocities and spins, all four
force components, a bond count that leaves a partial batch.
"""

import numpy as np
import pytest

from tibpm.laws import make_law
from tibpm.model import GroupMotion, Simulation
from tibpm.packing import random_packing
from tibpm.system import build_system

STEPS = 40
#: agreement asked of the parallel paths: they sum the same terms in another order (and the
#: SIMD code contracts other products into fused multiply-adds), so they differ by rounding
RTOL = 1e-9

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
    plate = GroupMotion(amplitude=(2e-6, 0.0, 1e-6), omega=2000.0)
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
    paths = {"pool": dict(serial_below=0, lanes=False),
             "lanes": dict(serial_below=0, lanes=True)}
    if law_name == "elastic":
        # the GPU defaults, on the CPU: atomic adds, history slot-major
        paths["atomic adds"] = dict(serial_below=0, lanes=False, atomic_accumulate=True,
                                    hist_layout="channel")
    for name, kw in paths.items():
        sim, got = run(system, v0, w0, law_name, **kw)
        if name == "pool" and law_name == "elastic":
            assert sim.simd == 8 and sim.hist_layout == "block"
        for key, want in ref.items():
            scale = np.abs(want).max()
            err = np.abs(got[key] - want).max()
            assert err <= RTOL * scale, f"{name}, {key}: max error {err:.3g} of {scale:.3g}"


def test_path_choice_takes_the_faster_and_retimes_the_other():
    """Lanes or pool per call: both timed first, then the faster one, the other every
    ``lanes_explore`` calls (so a load that comes or goes is noticed)."""
    from types import SimpleNamespace

    from tibpm.model import TUNING

    state = SimpleNamespace(_calls=0, _path_cost={"lanes": None, "pool": None})
    choose = lambda: Simulation._choose_path(state)  # noqa: E731
    assert choose() == "lanes"
    state._path_cost["lanes"] = 2e-3
    assert choose() == "pool"
    state._path_cost["pool"] = 1e-3
    picks = [choose() for _ in range(4 * TUNING["lanes_explore"])]
    assert picks.count("lanes") == 4 and picks.count("pool") == len(picks) - 4
    state._path_cost["pool"] = 3e-3
    assert choose() == "lanes"
