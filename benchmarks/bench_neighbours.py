"""Benchmark: cell-list neighbour search and bond creation for ~10⁵ particles.

    python benchmarks/bench_neighbours.py [--particles 100000]

Prints one row per packing: particles, bonds, wall time of the search + bond creation (s).
The brief asks for under 10 s on a 2-core machine.
"""

import argparse
import time

import numpy as np

from tibpm.sample.bonding import bond_radius, find_bonds
from tibpm.sample.packing import cubic_lattice, fcc_lattice, random_packing


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=100_000)
    args = ap.parse_args()
    n = args.particles
    r = 0.5e-3
    side = round(n ** (1 / 3))
    fcc_side = round((n / 4) ** (1 / 3))
    box = (n / 0.5 * 4 / 3 * np.pi * (0.3e-3) ** 3) ** (1 / 3)
    cases = {
        "cubic lattice": lambda: cubic_lattice((side, side, side), r)[:2],
        "fcc lattice": lambda: fcc_lattice((fcc_side, fcc_side, fcc_side), r)[:2],
        "random, φ = 0.5": lambda: random_packing([box] * 3, 0.5, 0.3e-3, 0.03e-3, seed=1,
                                                  relax_iterations=0)[:2],
    }
    print(f"{'packing':18s} {'particles':>10s} {'bonds':>10s} {'search + bonds [s]':>19s}")
    for name, make in cases.items():
        x, rad = make()
        t0 = time.perf_counter()
        i, j, length = find_bonds(x, rad, 1.1)
        bond_radius(length, rad[i], rad[j])
        wall = time.perf_counter() - t0
        print(f"{name:18s} {len(x):10d} {len(i):10d} {wall:19.3f}")


if __name__ == "__main__":
    main()
