"""Where a step's time goes: the bond loop and the particle loop of the thread-pool step, each
timed alone and interleaved with the whole step, on the benchmark block of bench_bonds.py
(the gather mode: `accumulate="gather"`; the default domains step has no separate loops).

    python benchmarks/bench_phases.py --sizes 1e5,3e5 --law elastic

Prints ns per bond (best and median of the samples) for: the whole step (``open``: particle loop
then bond loop, one launch), the two loops launched one after the other (``split``), the bond
loop alone, the particle loop alone (force gather over the CSR list, half-kicks, drift).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1e5,3e5", help="target bond counts, comma separated")
    ap.add_argument("--law", default="elastic", choices=["elastic", "maxwell"])
    ap.add_argument("--samples", type=int, default=8)
    args = ap.parse_args(argv)

    import taichi as ti

    from tibpm.engine import Simulation
    from tibpm.runtime import init_taichi

    init_taichi("cpu")
    import bench_bonds as bb

    print("| law | bonds | particles | phase | ns/bond best | ns/bond median |")
    print("|---|---:|---:|---|---:|---:|")
    for size in [int(float(s)) for s in args.sizes.split(",")]:
        system, v0 = bb.block_system(size, "cubic")
        sim = Simulation(system, bb.make_law(args.law), 1e-6, alpha=0.4, tangential=True,
                         moments=True, spin=False, accumulate="gather")
        sim.v.from_numpy(v0)
        if sim.kit.bonds_only is None or sim.kit.particles_only is None:
            raise SystemExit("needs the gather mode with batches (a CPU arch)")
        dt, nb = sim.dt, system.n_bonds
        phases = {"open": lambda: sim.kit.step_open(dt, 0.0, 1),
                  "split": lambda: (sim.kit.particles_only(dt, 0.0), sim.kit.bonds_only(dt)),
                  "bond loop": lambda: sim.kit.bonds_only(dt),
                  "particle loop": lambda: sim.kit.particles_only(dt, 0.0)}
        for run in phases.values():
            run()
        ti.sync()
        reps = max(3, int(2e6 / nb))
        cost = {k: [] for k in phases}
        for _ in range(args.samples):
            for name, run in phases.items():
                t0 = time.perf_counter()
                for _ in range(reps):
                    run()
                ti.sync()
                cost[name].append((time.perf_counter() - t0) / reps / nb * 1e9)
        for name, c in cost.items():
            print(f"| {args.law} | {nb} | {system.n_particles} | {name} | {min(c):.1f} | "
                  f"{np.median(c):.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
