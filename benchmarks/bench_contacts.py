"""Benchmark: Hertz–Mindlin contact throughput of tibpm on a packed bed.

    python benchmarks/bench_contacts.py [--side 46] [--steps 400] [--json]

The bed: a simple cubic block of side³ spheres (r = 0.5 mm, 2500 kg/m³) squeezed to a spacing
of 0.999 d, so every lattice neighbour pair is in contact (3 side² (side − 1) contacts, about
3e5 for side = 46, about 1e5 spheres), on a floor wall under gravity, no bonds; E = 1e7 Pa,
ν = 0.3, e = 0.5, μ = 0.5; Δt = 0.2 of the contact's stable step. The figure of merit is
contact_steps_per_s = contacts × steps / wall time of the timed steps (a warm-up call
compiles first). The neighbour rebuilds in the timed steps, the time of one warm rebuild and
of one step are printed.
One row per run: code, ranks (CPU threads for tibpm), contacts, contact_steps_per_s.
LAMMPS (pair_style granular hertz/material + mindlin) is not run by this script: the
comparison the issue asks for needs a LAMMPS install (see benchmarks/lammps_bpm.py).
"""

import argparse
import json
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=46)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from tibpm.runtime import init_taichi

    init_taichi(arch=args.arch, precision="f64")
    from tibpm.engine import ContactMaterial, Contacts, Gravity, Simulation, Wall, Walls
    from tibpm.laws import make_law
    from tibpm.system import build_system

    r, n = 0.5e-3, args.side
    spacing = 0.999 * 2 * r
    grid = (np.arange(n) + 0.5) * spacing
    x = np.stack(np.meshgrid(grid, grid, grid, indexing="ij"), -1).reshape(-1, 3)
    box = np.array([[0.0] * 3, [n * spacing] * 3])
    system = build_system(x, np.full(len(x), r), 2500.0, 1.0, box)
    empty = np.zeros(0, int)
    import dataclasses

    system = dataclasses.replace(system, bond_i=empty, bond_j=empty,
                                 rest_length=np.zeros(0), bond_radius=np.zeros(0))
    mat = ContactMaterial(E=1e7, nu=0.3, restitution=0.5, friction=0.5)
    contacts = Contacts(mat, skin=0.2 * r, max_partners=8)
    floor = Walls([Wall("plane", point=(0.0, 0.0, 0.5 * spacing - r), material=mat)], mat)
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), 1e-7,
                     terms=[contacts, floor, Gravity((0, 0, -9.81))], serial_below=0)
    sim.set_dt(0.2 * sim.term_stable_dt())
    sim.step(10)  # compiles
    import taichi as ti

    ti.sync()
    rebuilds, cost = contacts.neighbours.rebuilds, contacts.neighbours.rebuild_seconds
    clock = time.perf_counter()
    sim.step(args.steps)
    ti.sync()
    wall = time.perf_counter() - clock
    clock = time.perf_counter()
    for _ in range(3):
        contacts.neighbours.rebuild()  # the cost of a warm rebuild
    per_rebuild = (time.perf_counter() - clock) / 3
    n_contacts = 3 * n * n * (n - 1)
    threads = int(getattr(ti.lang.impl.current_cfg(), "cpu_max_num_threads", 1) or 1)
    row = {"code": "tibpm", "ranks": threads, "contacts": n_contacts,
           "contact_steps_per_s": n_contacts * args.steps / wall,
           "particles": int(system.n_particles), "steps": args.steps, "dt_s": sim.dt,
           "rebuilds": contacts.neighbours.rebuilds - rebuilds,
           "rebuild_seconds": contacts.neighbours.rebuild_seconds - cost,
           "rebuild_seconds_each": per_rebuild,
           "step_seconds": wall / args.steps,
           "path": "serial" if sim.serial else "pool", "arch": args.arch}
    if args.json:
        print(json.dumps([row]))
    else:
        print(f"{'code':6s} {'ranks':>5s} {'contacts':>9s} {'contact_steps_per_s':>20s} "
              f"{'rebuilds':>8s} {'s/rebuild':>9s} {'s/step':>9s}")
        print(f"{row['code']:6s} {row['ranks']:5d} {n_contacts:9d} "
              f"{row['contact_steps_per_s']:20.3e} {row['rebuilds']:8d} "
              f"{row['rebuild_seconds_each']:9.4f} {row['step_seconds']:9.4f}")


if __name__ == "__main__":
    main()
