"""Force terms and motion profiles of the engine: gravity (and its rule under mass
scaling), a scene compiles no code of a term it does not list, piecewise motion tables, a
change of motion mid-run without a snap, and a bond of zero length stops the run by name."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from tibpm.engine import Gravity, InstabilityError, Motion, Simulation
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R = 0.5e-3
RHO = 1000.0
K = 1.0e6
G = np.array([0.0, 0.0, -9.81])


def pair(vertical=True, group=None):
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -2 * R]] if vertical else
                 [[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0]])
    return build_system(x, [R, R], RHO, 1.05, np.array([[-3 * R] * 3, [3 * R] * 3]),
                        group=group)


def test_gravity_free_fall_is_exact(taichi):
    """A free bonded pair falls as z(t) = z0 + ½ g t² (Verlet is exact for a constant
    acceleration): to 1e-9 of the fall (the rounding of positions of 1e-3 m); with mass scaling
    S the real weight acts on the scaled mass, so the pair falls at g/S."""
    law = make_law("elastic", {"k": K})
    n, dt = 2000, 1e-6
    for scale in (1.0, 100.0):
        system = pair().scale_density(scale)
        sim = Simulation(system, law, dt, terms=[Gravity(G, mass_scale=scale)])
        sim.step(n)
        t = n * dt
        fall = sim.x.to_numpy()[:, 2] - system.position[:, 2]
        want = 0.5 * G[2] / scale * t * t
        assert np.abs(fall - want).max() < 1e-9 * abs(want), (scale, fall, want)


@pytest.mark.parametrize("scale", [1.0, 100.0])
def test_hanging_particle_is_held_by_its_real_weight(taichi, scale):
    """A particle hanging from a fixed one on an elastic bond stretched by δ = m g / y (y = kA/L,
    m the real mass) stays put, with or without mass scaling: the term applies the real weight
    (a weight scaled with the mass would pull it down by (S - 1) δ)."""
    system = pair(group=np.array([1, 0])).scale_density(scale)
    law = make_law("elastic", {"k": K})
    sim = Simulation(system, law, 1e-6, motions={1: Motion()},
                     terms=[Gravity(G, mass_scale=scale)])
    y = K * np.pi * system.bond_radius[0] ** 2 / system.rest_length[0]
    delta = system.mass[1] / scale * 9.81 / y
    x = system.position.copy()
    x[1, 2] -= delta
    sim.x.from_numpy(x)
    sim.compute_forces()
    sim.step(2000)
    moved = sim.x.to_numpy()[1, 2] - x[1, 2]
    assert abs(moved) < 1e-9 * delta, (moved, delta)


def test_a_scene_without_gravity_compiles_no_gravity_code():
    """The compiled IR of the closing half-kick (Taichi's print_ir, in a subprocess): with the
    gravity term it reads the term's g field; a simulation built without the term, in the same
    process, has a kick that reads no such field and is shorter."""
    script = textwrap.dedent("""
        import numpy as np, taichi as ti
        ti.init(arch=ti.cpu, default_fp=ti.f64, print_ir=True, offline_cache=False)
        from tibpm.engine import Gravity, Simulation
        from tibpm.laws import make_law
        from tibpm.sample.system import build_system
        x = np.array([[0.0, 0, 0], [1e-3, 0, 0]])
        system = build_system(x, [5e-4, 5e-4], 1000.0, 1.05, np.array([[-2e-3] * 3, [2e-3] * 3]))
        law = make_law("elastic", {"k": 1e6})
        g = Gravity()
        with_g = Simulation(system, law, 1e-6, terms=[g], tangential=False)
        plain = Simulation(system, law, 1e-6, tangential=False)
        print("GRAVITY_SNODE", g.g_field.snode.ptr.id, flush=True)
        print("=====WITH", flush=True)
        with_g.kit.close_step(1e-6)
        ti.sync()
        print("=====PLAIN", flush=True)
        plain.kit.close_step(1e-6)
        ti.sync()
        print("=====END", flush=True)
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=300, env=dict(os.environ, TI_LOG_LEVEL="info")).stdout
    snode = out.split("GRAVITY_SNODE", 1)[1].split()[0]
    with_ir = out.split("=====WITH", 1)[1].split("=====PLAIN", 1)[0]
    plain_ir = out.split("=====PLAIN", 1)[1].split("=====END", 1)[0]
    marker = f"S{snode}place"
    assert "close_step" in with_ir and "close_step" in plain_ir
    assert marker in with_ir
    assert marker not in plain_ir
    assert len(plain_ir) < len(with_ir)


def test_motion_table_ramp_hold_return(taichi):
    """A velocity table (ramp down at 2 mm/s for 1 ms, hold 1 ms, return at 2 mm/s) moves a
    prescribed group exactly as integrated by hand: -2 µm at the hold, back to 0 at the end;
    the displacement table of the same history gives the same path."""
    system = pair(group=np.array([1, 0]))
    law = make_law("elastic", {"k": K})
    v = 2e-3
    by_velocity = Motion(table_kind="velocity", table_times=(0.0, 1e-3, 1e-3 + 1e-12, 2e-3,
                                                             2e-3 + 1e-12, 3e-3),
                         table_values=((0, 0, -v), (0, 0, -v), (0, 0, 0), (0, 0, 0),
                                       (0, 0, v), (0, 0, v)))
    by_displacement = Motion(table_times=(0.0, 1e-3, 2e-3, 3e-3),
                             table_values=((0, 0, 0), (0, 0, -v * 1e-3), (0, 0, -v * 1e-3),
                                           (0, 0, 0)))
    for t, want in ((0.5e-3, -1e-6), (1.5e-3, -2e-6), (2.5e-3, -1e-6), (4e-3, 0.0)):
        for m in (by_velocity, by_displacement):
            assert abs(m.displacement(t)[2] - want) < 1e-12, (m.table_kind, t)
    sim = Simulation(system, law, 1e-6, tangential=False, motions={1: by_velocity})
    for t_end, want in ((1e-3, -2e-6), (2e-3, -2e-6), (3e-3, 0.0)):
        sim.step(int(round(t_end / 1e-6)) - sim.step_count)
        z = sim.x.to_numpy()[0, 2] - system.position[0, 2]
        assert abs(z - want) < 1e-11, (t_end, z, want)


def test_changing_a_motion_mid_run_does_not_snap_the_group_back(taichi):
    """A plate moving at 1 mm/s switched at t = 1 ms to an oscillation continues from where it
    is (-1 µm), not from its start (a snap would move it by 1 µm in one step)."""
    system = pair(group=np.array([1, 0]))
    law = make_law("elastic", {"k": K})
    sim = Simulation(system, law, 1e-6, tangential=False,
                     motions={1: Motion(velocity=(0.0, 0.0, -1e-3))})
    sim.step(1000)
    before = sim.x.to_numpy()[0, 2]
    sim.set_motion(1, Motion(amplitude=(0.0, 0.0, 1e-7), omega=1000.0))
    sim.step(1)
    after = sim.x.to_numpy()[0, 2]
    assert abs(before - system.position[0, 2] + 1e-6) < 1e-12
    assert abs(after - before) < 2e-10, (before, after)


def test_a_bond_of_zero_length_stops_the_run_naming_it(taichi):
    """Two bonded particles driven into one another (one prescribed onto the other's place):
    InstabilityError naming bond 0 and the step, no NaN in the state."""
    x = np.array([[0.0, 0.0, 0.0], [2 * R, 0.0, 0.0], [4 * R, 0.0, 0.0]])
    system = build_system(x, [R, R, R], RHO, 1.05, np.array([[-3 * R] * 3, [6 * R] * 3]),
                          group=np.array([2, 1, 0]))
    law = make_law("elastic", {"k": K})
    # group 1 (particle 1) moves onto particle 0 (group 2, held) at t = 1 ms and stays there
    motion = Motion(table_times=(0.0, 1e-3), table_values=((0, 0, 0), (-2 * R, 0, 0)))
    sim = Simulation(system, law, 1e-6, tangential=True, motions={1: motion, 2: Motion()})
    with pytest.raises(InstabilityError, match=r"bond 0 \(particles 0 and 1\) has zero length") as e:
        sim.run(2000, every=2000, check_every=10)
    assert e.value.bond == 0 and 1000 <= e.value.step <= 1010
    state = sim.state()
    for name in ("position", "velocity", "force", "torque"):
        assert np.all(np.isfinite(state[name])), name  # the zero-length bond's force is zero
    assert np.all(np.isfinite(sim.group_forces()))
    assert np.all(np.isfinite(sim.bond_forces()["force"]))


def test_scene_describe_lists_what_the_run_compiles(taichi):
    """``tibpm scene describe`` words = the built Simulation's own list, gravity included."""
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import build as common
    from tibpm.scenes import free_vibration

    scene = load_scene("free_vibration", ["gravity.g=[0, 0, -9.81]", "bonds.moments=true"])
    system, law, dt, _ = free_vibration.build(scene)
    sim = Simulation(system, law, dt, terms=common.scene_terms(scene),
                     **common.bond_flags(scene))
    described = free_vibration.describe_terms(scene)
    assert described == sim.describe_terms()
    assert any(line.startswith("gravity g = (0, 0, -9.81)") for line in described)
    plain = free_vibration.describe_terms(load_scene("free_vibration"))
    assert not any(line.startswith("gravity") for line in plain)
    assert "gravity" in plain[-1] and plain[-1].startswith("not compiled")
