"""The frictionless elastic box (an energy check): spheres on a cubic grid with random
velocities in a box of six Hertz plane walls, Hertz contacts without friction or damping, no
bonds; its total energy, kinetic plus the Hertz elastic energy (8/15) E* √R* δ^{5/2} of every
particle and wall contact, is conserved up to Verlet's error."""

from __future__ import annotations

import numpy as np

R, RHO, SPACING = 0.5e-3, 2500.0, 2e-3  # sphere radius m, density kg/m³, grid spacing m


def hertz_energy(e_star, r_star, delta):
    """(8/15) E* √R* δ^{5/2} (J): the elastic energy of Hertz contacts at overlaps δ (m)."""
    return 8.0 / 15.0 * e_star * np.sqrt(r_star) * delta ** 2.5


def elastic_box(per_side: int, speed: float = 0.1, safety: float = 0.03, seed: int = 3):
    """The box of per_side³ spheres (side per_side × 2 mm), velocities normal with standard
    deviation ``speed`` (m/s) per component, Δt = ``safety`` × the stable contact step at 1 %
    overlap. Returns (sim, contacts term, energy function sim -> J)."""
    from scipy.spatial import cKDTree

    from tibpm.engine.contact_law import ContactMaterial, pair_constants
    from tibpm.engine.simulation import Simulation
    from tibpm.engine.terms import Contacts, Wall, Walls
    from tibpm.laws import make_law
    from tibpm.sample.system import build_system

    side = per_side * SPACING
    grid = (np.arange(per_side) + 0.5) * SPACING
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    system = build_system(x, np.full(len(x), R), RHO, 1.0, np.array([[0.0] * 3, [side] * 3]))
    assert system.n_bonds == 0
    mat = ContactMaterial(E=1e7, nu=0.3, restitution=1.0, friction=0.0)
    walls = [Wall("plane", point=tuple(side * (a == axis and far) for a in range(3)),
                  normal=tuple((-1.0 if far else 1.0) * (a == axis) for a in range(3)),
                  material=mat)
             for axis in range(3) for far in (False, True)]
    contacts = Contacts(mat, tangential=False, skin=0.5 * R)
    law = make_law("elastic", {"k": 1e6})
    sim = Simulation(system, law, 1e-7, tangential=False,
                     terms=[contacts, Walls(walls, mat, tangential=False)])
    sim.set_dt(safety * contacts.stable_dt(sim))
    sim.v.from_numpy(np.random.default_rng(seed).normal(0.0, speed, (len(x), 3)))
    e_star = pair_constants(mat, mat, "hertz")[0]

    def energy(sim) -> float:
        pos, vel = sim.x.to_numpy(), sim.v.to_numpy()
        total = 0.5 * np.sum(sim.mass * np.sum(vel * vel, axis=1))
        pairs = cKDTree(pos).query_pairs(2 * R, output_type="ndarray")
        d = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
        total += hertz_energy(e_star, R / 2, np.maximum(2 * R - d, 0.0)).sum()
        for wall_at in (0.0, side):
            total += hertz_energy(e_star, R, np.maximum(R - np.abs(pos - wall_at), 0.0)).sum()
        return float(total)

    return sim, contacts, energy
