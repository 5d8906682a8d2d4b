"""A frictionless elastic box of 1,000 spheres conserves energy: spheres on a
10 × 10 × 10 grid with random velocities (0.1 m/s a component) in a box of six Hertz walls,
Hertz contacts without friction or damping (:mod:`tibpm.engine.elastic_box`). Kinetic plus
Hertz elastic energy stays within 1e-4 of its start over 1e5 steps (measured 5.3e-6), with
Δt = 0.03 of the stable step at 1 % overlap; the spheres travel about 24 grid gaps, so
thousands of collisions and hundreds of neighbour-list rebuilds happen on the way. About 6 s
of stepping on one CPU thread."""

from tibpm.engine.elastic_box import elastic_box

STEPS, CHECKS = 100_000, 20


def test_elastic_box_of_1000_spheres_conserves_energy(taichi):
    sim, contacts, energy = elastic_box(10)
    assert sim.system.n_particles == 1000
    start = energy(sim)
    worst = 0.0
    for _ in range(CHECKS):
        sim.step(STEPS // CHECKS)
        worst = max(worst, abs(energy(sim) / start - 1))
    assert sim.step_count == STEPS
    assert worst < 1e-4, worst
    assert contacts.neighbours.rebuilds > 100
