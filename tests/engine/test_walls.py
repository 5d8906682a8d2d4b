"""Walls against analytic answers: a sphere resting on a plane under gravity
(reaction m g, Hertz static overlap), carried by a plane moving at a set speed, a sphere on
an incline (rolling without slip at 5/7 g sin θ; sliding at g (sin θ − μ cos θ) above
tan θ = 7/2 μ), and a sphere bouncing off a cylinder from inside."""

import dataclasses
import math

import numpy as np
import pytest

from tibpm.engine import ContactMaterial, Gravity, Motion, Simulation, Wall, Walls
from tibpm.engine.contact_law import pair_constants
from tibpm.laws import make_law
from tibpm.sample.system import build_system

R = 1.0e-3      # m
RHO = 2500.0    # kg/m³
G = 9.81
LAW = make_law("elastic", {"k": 1.0e6})
MAT = ContactMaterial(E=1e8, nu=0.3, restitution=0.3, friction=0.5)


def one_sphere(x0):
    system = build_system(np.array([x0], float), [R], RHO, 1.0,
                          np.array([[-0.05] * 3, [0.05] * 3]))
    return system


def static_overlap(load):
    e_star = pair_constants(MAT, MAT, "hertz")[0]
    return (3 * load / (4 * e_star * math.sqrt(R))) ** (2 / 3)


@pytest.mark.parametrize("speed", [0.0, 2e-3])
def test_sphere_resting_on_a_plane(taichi, speed):
    """Dropped from just above a plane (damped contact, e = 0.3), after 0.03 s the sphere
    rests: the plane carries m g to 1e-6 relative, the overlap is the Hertz static overlap
    (3 m g / (4 E* √R))^{2/3} to 1e-4, and a plane moving up at 2 mm/s carries it up at that
    speed (to 1e-6 m/s)."""
    system = one_sphere((0.0, 0.0, R))
    walls = Walls([Wall("plane", material=MAT, motion=Motion(velocity=(0, 0, speed)))], MAT)
    sim = Simulation(system, LAW, 1e-5, terms=[Gravity((0, 0, -G)), walls])
    sim.step(3000)
    mg = system.mass[0] * G
    force = walls.record(sim)["wall_force"][0][0]
    assert abs(force[2] / -mg - 1) < 1e-9, (force, mg)      # measured 2.4e-12
    z = sim.x.to_numpy()[0, 2]
    overlap = R - (z - speed * sim.time)
    assert abs(overlap / static_overlap(mg) - 1) < 1e-9, (overlap, static_overlap(mg))  # 4.4e-12
    assert abs(sim.v.to_numpy()[0, 2] - speed) < 1e-12   # measured 9.1e-15 m/s


def incline_acceleration(theta, mu, rolling=None, samples=40):
    """The acceleration (m/s²) down a plane tilted by θ of a sphere released at rest on it
    (``samples`` × 0.5 ms fitted by a parabola), and its speed down the plane at the end
    (m/s); rolling: the wall contact's rolling resistance."""
    normal = (-math.sin(theta), 0.0, math.cos(theta))
    mat = dataclasses.replace(MAT, friction=mu)
    load = RHO * 4 / 3 * math.pi * R ** 3 * G * math.cos(theta)
    x0 = np.array(normal) * (R - static_overlap(load))
    walls = Walls([Wall("plane", normal=normal, material=mat)], mat, rolling=rolling)
    sim = Simulation(one_sphere(x0), LAW, 1e-5, terms=[Gravity((0, 0, -G)), walls])
    down = np.array([-math.cos(theta), 0.0, -math.sin(theta)])
    times, along = [], []
    for _ in range(samples):
        sim.step(50)
        times.append(sim.time)
        along.append((sim.x.to_numpy()[0] - x0) @ down)
    fit = np.polyfit(np.array(times), np.array(along), 2)
    return 2 * fit[0], float(sim.v.to_numpy()[0] @ down)


def test_sphere_rolls_down_an_incline_without_slip(taichi):
    """θ = 20°, μ = 0.5 (tan θ = 0.36 < 7/2 μ): a = 5/7 g sin θ within 1 % (a free sphere, no
    rolling resistance)."""
    theta = math.radians(20)
    a, _ = incline_acceleration(theta, 0.5)
    assert abs(a / (5 / 7 * G * math.sin(theta)) - 1) < 1e-4, a      # measured 3.4e-5


def test_sphere_slides_above_seven_halves_mu(taichi):
    """μ = 0.05, θ = 20° (tan θ = 0.36 > 7/2 μ = 0.175): it slides, a = g (sin θ − μ cos θ)
    within 1 %."""
    theta, mu = math.radians(20), 0.05
    a, _ = incline_acceleration(theta, mu)
    assert abs(a / (G * (math.sin(theta) - mu * math.cos(theta))) - 1) < 2e-7, a   # 4.6e-8


def test_sphere_bounces_inside_a_cylinder(taichi):
    """An elastic frictionless sphere moving radially at 0.2 m/s inside a cylinder of radius
    5R along z rebounds with its speed reversed (to 1e-3, Δt = 1/130 of the contact) and stays
    inside; the cylinder takes the impulse 2 m v (its recorded force summed over the steps, to
    1 %)."""
    elastic = ContactMaterial(E=1e8, nu=0.3, restitution=1.0, friction=0.0)
    system = one_sphere((3.95 * R, 0.0, 0.0))
    walls = Walls([Wall("cylinder_inside", radius=5 * R, material=elastic)], elastic,
                  tangential=False)
    sim = Simulation(system, LAW, 1e-6, terms=[walls], tangential=False)
    sim.v.from_numpy(np.array([[0.2, 0.0, 0.0]]))
    impulse = 0.0
    for _ in range(700):
        sim.step(1)
        impulse += walls.record(sim)["wall_force"][0][0][0] * sim.dt
    v = sim.v.to_numpy()[0]
    assert abs(v[0] / -0.2 - 1) < 2e-5, v      # measured 4.9e-6
    assert np.linalg.norm(sim.x.to_numpy()[0, :2]) < 4 * R
    assert abs(impulse / (2 * system.mass[0] * 0.2) - 1) < 1e-5, impulse     # measured 2.5e-6
