"""How far the volumetric terms raise Poisson's ratio (issue 15): the static homogenisation
(tibpm.mechanics.network_solver with the term) of a periodic random packing and of the cubic
lattice, for K/k from 0 to 1e4: the bond-based dilatation with LPS's weights and with the
exact affine weights (tibpm.mechanics.bond_dilatation), and the nodal volume of the tetrahedra
(tibpm.mechanics.node_volumes); then the K that reaches each target ν (0.1, 0.3, 0.45, 0.49), or how far
it falls short.

    python benchmarks/volumetric_report.py > results/volumetric.md
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from tibpm.mechanics.network_solver import bulk_factors
from tibpm.mechanics.volumetric_targets import bulk_ratio_for_poisson
from tibpm.sample.packing import cubic_lattice, random_packing
from tibpm.sample.system import build_system

RATIOS = (0.0, 0.1, 1.0, 10.0, 100.0, 1e3, 1e4)
TARGETS = (0.1, 0.3, 0.45, 0.49)
ALPHA = 1.0
#: "lps", "exact": the bond-based term (tibpm.mechanics.bond_dilatation); "nodal": the nodal-volume term
WEIGHTS = ("lps", "exact", "nodal")


def packings():
    x, r, box = cubic_lattice((4, 4, 4), 0.5e-3)
    yield "cubic 4³", build_system(x, r, 1000.0, 1.05, box, periodic=(True,) * 3)
    size = np.full(3, 5e-3)
    x, r, _ = random_packing(size, 0.55, 0.3e-3, 0.05e-3, seed=3, periodic=(True,) * 3)
    yield "random (seed 3)", build_system(x, r, 1000.0, 1.15, np.array([np.zeros(3), size]),
                                          periodic=(True,) * 3)


def main() -> int:
    t0 = time.perf_counter()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    print("# The volumetric term: how far it raises Poisson's ratio\n")
    print("Regenerate: `python benchmarks/volumetric_report.py > results/volumetric.md` "
          f"(this page: commit {commit}, {time.strftime('%Y-%m-%d')}).\n")
    print("Static homogenisation of fully periodic packings (`tibpm.mechanics.network_solver."
          "bulk_factors(..., bulk_ratio=K/k)`: the energy minimised over the non-affine "
          f"displacements and rotations), bonds with α = {ALPHA:g}, tangential and moment "
          "channels on; factors per unit bond modulus k; ν = C12/(C11 + C12) (means over the "
          "axes).\n")
    rows, shortfalls = [], []
    for name, system in packings():
        z = float(np.mean(system.coordination()))
        print(f"## {name}: {system.n_particles} particles, {system.n_bonds} bonds, "
              f"coordination {z:.2f}\n")
        print("| K/k | weights | G/k (C44..C66) | K_bulk/k | ν |")
        print("|---:|---|---:|---:|---:|")
        top = {}
        for weights in WEIGHTS:
            for r in RATIOS:
                b = bulk_factors(system, ALPHA, True, True, bulk_ratio=r, volumetric_weights=weights)
                top[weights] = b.poisson_ratio
                print(f"| {r:g} | {weights} | {b.shear_factor:.5f} | {b.bulk_factor:.5f} | "
                      f"{b.poisson_ratio:.5f} |")
        print()
        print("| target ν | weights | K/k | ν reached | G/k |")
        print("|---:|---|---:|---:|---:|")
        for nu in TARGETS:
            for weights in WEIGHTS:
                if nu > top[weights]:
                    print(f"| {nu:g} | {weights} | not reached | {top[weights]:.4f} at K = "
                          f"{RATIOS[-1]:g} k | |")
                    shortfalls.append((name, nu, weights, top[weights]))
                    continue
                t = bulk_ratio_for_poisson(system, nu, ALPHA, True, True, weights=weights)
                print(f"| {nu:g} | {weights} | {t.bulk_ratio:.5g} | "
                      f"{t.factors.poisson_ratio:.5f} | {t.factors.shear_factor:.5f} |")
                rows.append((name, nu, weights, t.bulk_ratio))
        print()
    print("## What it shows\n")
    reached = {w: max((s for s in rows if s[0].startswith("random") and s[2] == w),
                      key=lambda s: s[1], default=None) for w in WEIGHTS}
    stalls = {s[2]: s[3] for s in shortfalls if s[0].startswith("random")}
    print("On the cubic lattice every neighbourhood is isotropic and each term adds exactly "
          "K to C11 and C12 (ν = K/(k + 2K) → ½). On the random packing a particle dilatation "
          "built from its own bonds (LPS's weights, or the exact affine ones) does not add up to "
          "the cell's volume change for a non-affine displacement: the particles relax it, the "
          "bulk modulus the term adds saturates as K grows, and ν stalls below ½ ("
          + ", ".join(f"{w} weights: ν = {v:.3f} at K = {RATIOS[-1]:g} k" for w, v in
                      sorted(stalls.items()))
          + "). The nodal volume of the tetrahedra sums to the cell's volume for every "
          "displacement field, so it adds K to the bulk modulus whatever the particles do and "
          + (f"reaches ν = {reached['nodal'][1]:g} at K = {reached['nodal'][3]:.4g} k"
             if reached["nodal"] else "reaches no target")
          + ", its shear factor within a few per cent of the bonds' own. The scenes take the "
          "nodal-volume term (`[volumetric] kind = \"nodal\"`, the default).\n")
    print(f"(report time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
