"""The static description of a bonded particle sample (numpy), built before Taichi starts.

:func:`build_system` turns a packing into particles with masses and moments of inertia, finds
the bonds, and assigns groups (0: free; others: prescribed motion, e.g. plates).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tibpm.sample.bonding import bond_radius, find_bonds


@dataclass
class BondedSystem:
    """Particles (N) and bonds (B) of a sample, SI units.

    position (N, 3) m; radius (N,) m; mass (N,) kg; inertia (N,) kg·m² (solid spheres,
    2/5 m r²); group (N,) int (0 = free). bond_i, bond_j (B,) int; rest_length (B,) m;
    bond_radius (B,) m. box (2, 3) m: lower and upper corner; periodic (3,) bool.
    """

    position: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    group: np.ndarray
    bond_i: np.ndarray
    bond_j: np.ndarray
    rest_length: np.ndarray
    bond_radius: np.ndarray
    box: np.ndarray
    periodic: np.ndarray = field(default_factory=lambda: np.zeros(3, bool))

    @property
    def n_particles(self) -> int:
        return len(self.radius)

    @property
    def n_bonds(self) -> int:
        return len(self.bond_i)

    @property
    def box_size(self) -> np.ndarray:
        return self.box[1] - self.box[0]

    def coordination(self) -> np.ndarray:
        """Bonds per particle, (N,) int."""
        return np.bincount(np.concatenate([self.bond_i, self.bond_j]),
                           minlength=self.n_particles)

    def scale_density(self, factor: float) -> "BondedSystem":
        """A copy with every mass and moment of inertia times ``factor`` (mass scaling)."""
        import dataclasses

        return dataclasses.replace(self, mass=self.mass * factor, inertia=self.inertia * factor)


def build_system(position, radius, density: float, bond_lambda: float, box,
                 periodic=(False, False, False), group=None, radius_mode="area_matched",
                 radius_fraction=1.0) -> BondedSystem:
    """Particles of ``density`` (kg/m³) bonded by the increased-radii rule with factor λ."""
    position = np.asarray(position, dtype=float)
    radius = np.asarray(radius, dtype=float)
    box = np.asarray(box, dtype=float)
    periodic = np.asarray(periodic, dtype=bool)
    mass = density * 4.0 / 3.0 * np.pi * radius ** 3
    inertia = 0.4 * mass * radius ** 2
    i, j, length = find_bonds(position, radius, bond_lambda, box[1] - box[0], periodic)
    rb = bond_radius(length, radius[i], radius[j], radius_mode, radius_fraction)
    group = np.zeros(len(radius), np.int32) if group is None else np.asarray(group, np.int32)
    return BondedSystem(position, radius, mass, inertia, group, i, j, length, rb, box, periodic)
