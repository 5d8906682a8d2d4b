"""Benchmark: Hertz–Mindlin contact throughput of tibpm on a packed bed, against LAMMPS.

    python benchmarks/bench_contacts.py [--side 46] [--steps 400] [--threads 1,2]
                                        [--ranks 1,2] [--json]

The bed: a settled simple cubic block of side³ spheres (r = 0.5 mm, 2500 kg/m³), periodic in
x and y with a horizontal spacing of 0.999 d, on a floor wall under gravity, each layer placed
at the Hertz overlap of the weight it carries, so every lattice neighbour pair is in contact
and at rest (2 side³ + side² (side − 1) contacts, about 2.9e5 for side = 46, about 1e5
spheres), no bonds; E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5; Δt = 0.2 of the contact's stable
step. The figure of merit is
contact_steps_per_s = contacts × steps / wall time of the timed steps (a warm-up call
compiles first). The neighbour rebuilds in the timed steps and the time of one warm rebuild
are given (``rebuilds``, ``rebuild_seconds_each``).

tibpm runs once per thread count (``--threads``, a fresh process each, Taichi's CPU threads);
LAMMPS (``pair_style granular``: ``hertz/material E e ν tangential mindlin NULL x_γt μ damping
coeff_restitution`` with x_γt = √(S_t/S_n) = √(4G*/E*), the same normal and tangential
dashpots as tibpm's; the same floor by ``fix wall/gran``, gravity, skin, bed and Δt) once per
rank count (``--ranks``, through mpiexec), its loop time from its log. LAMMPS is the PyPI
``lammps`` wheel (``pip install lammps mpich``, found as in benchmarks/lammps_bpm.py); when it
is missing the LAMMPS rows are skipped with a message.
One row per run: code, ranks (CPU threads for tibpm), contacts, contact_steps_per_s.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

RADIUS, DENSITY, SQUEEZE = 0.5e-3, 2500.0, 0.999
E, NU, RESTITUTION, FRICTION = 1e7, 0.3, 0.5, 0.5
SKIN = 0.2 * RADIUS


def bed_contacts(side: int) -> int:
    """Particle pairs in contact: x and y neighbours (periodic) and the vertical ones."""
    return 2 * side ** 3 + side * side * (side - 1)


def hertz_overlap(load: float, r_star: float) -> float:
    """δ (m) of an elastic Hertz contact of R* under ``load`` (N), the bed's material."""
    e_star = E / (2 * (1 - NU ** 2))
    return (3 * load / (4 * e_star * math.sqrt(r_star))) ** (2 / 3)


def bed(side: int):
    """Centres (side³, 3) m of the settled bed, the box (2, 3) m, the floor's height (m)."""
    spacing = SQUEEZE * 2 * RADIUS
    weight = DENSITY * 4 / 3 * math.pi * RADIUS ** 3 * 9.81
    floor = 0.0
    z = [floor + RADIUS - hertz_overlap(side * weight, RADIUS)]
    for k in range(side - 1):  # the contact above layer k carries side − k − 1 spheres
        z.append(z[-1] + 2 * RADIUS - hertz_overlap((side - k - 1) * weight, RADIUS / 2))
    grid = (np.arange(side) + 0.5) * spacing
    x = np.stack(np.meshgrid(grid, grid, np.array(z), indexing="ij"), -1).reshape(-1, 3)
    box = np.array([[0.0, 0.0, floor], [side * spacing, side * spacing, 2 * z[-1]]])
    return x, box, floor


def tibpm_row(side: int, steps: int, threads: int, arch: str = "cpu") -> dict:
    """Time tibpm on the bed in this process (Taichi started here with ``threads``)."""
    from tibpm.runtime import init_taichi

    init_taichi(arch=arch, precision="f64", cpu_threads=threads if arch == "cpu" else None)
    import dataclasses

    import taichi as ti

    from tibpm.engine import ContactMaterial, Contacts, Gravity, Simulation, Wall, Walls
    from tibpm.laws import make_law
    from tibpm.sample.system import build_system

    x, box, floor_at = bed(side)
    system = build_system(x, np.full(len(x), RADIUS), DENSITY, 1.0, box,
                          periodic=(True, True, False))
    empty = np.zeros(0, int)
    system = dataclasses.replace(system, bond_i=empty, bond_j=empty,
                                 rest_length=np.zeros(0), bond_radius=np.zeros(0))
    mat = ContactMaterial(E=E, nu=NU, restitution=RESTITUTION, friction=FRICTION)
    contacts = Contacts(mat, skin=SKIN, max_partners=8)
    floor = Walls([Wall("plane", point=(0.0, 0.0, floor_at), material=mat)], mat)
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), 1e-7,
                     terms=[contacts, floor, Gravity((0, 0, -9.81))], serial_below=0)
    sim.set_dt(0.2 * sim.term_stable_dt())
    sim.step(10)  # compiles
    ti.sync()
    rebuilds, cost = contacts.neighbours.rebuilds, contacts.neighbours.rebuild_seconds
    clock = time.perf_counter()
    sim.step(steps)
    ti.sync()
    wall = time.perf_counter() - clock
    timed_rebuilds = contacts.neighbours.rebuilds - rebuilds
    timed_cost = contacts.neighbours.rebuild_seconds - cost
    clock = time.perf_counter()
    for _ in range(3):
        contacts.neighbours.rebuild()  # the cost of a warm rebuild
    per_rebuild = (time.perf_counter() - clock) / 3
    n_contacts = bed_contacts(side)
    threads = int(getattr(ti.lang.impl.current_cfg(), "cpu_max_num_threads", 1) or 1)
    return {"code": "tibpm", "ranks": threads, "contacts": n_contacts,
            "contact_steps_per_s": n_contacts * steps / wall,
            "particles": int(system.n_particles), "steps": steps, "dt_s": sim.dt,
            "rebuilds": timed_rebuilds, "rebuild_seconds": timed_cost,
            "rebuild_seconds_each": per_rebuild, "step_seconds": wall / steps,
            "path": "serial" if sim.serial else "pool", "arch": arch,
            "loadavg": os.getloadavg()[0]}


def tangential_damping_factor() -> float:
    """x_γt of LAMMPS mindlin: γ_t/γ_n = √(S_t/S_n) = √(4G*/E*) for two bodies of one
    material (tibpm's dashpots, :mod:`tibpm.engine.contact_law`)."""
    e_star = E / (2 * (1 - NU ** 2))
    g_star = E / (4 * (2 - NU) * (1 + NU))
    return math.sqrt(4 * g_star / e_star)


def lammps_data(side: int) -> str:
    """The bed as a LAMMPS data file (atom_style sphere: id type diameter density x y z)."""
    x, box, _ = bed(side)
    lines = ["tibpm settled bed", "", f"{len(x)} atoms", "1 atom types",
             f"{box[0, 0]:.17g} {box[1, 0]:.17g} xlo xhi",
             f"{box[0, 1]:.17g} {box[1, 1]:.17g} ylo yhi",
             f"{box[0, 2]:.17g} {box[1, 2]:.17g} zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{k + 1} 1 {2 * RADIUS:.17g} {DENSITY:.17g} {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}"
              for k, p in enumerate(x)]
    return "\n".join(lines) + "\n"


def lammps_input(side: int, steps: int, warmup: int, dt: float, data_path: str) -> str:
    """The LAMMPS input of the same bed (units si), its atoms read from ``data_path``."""
    _, _, floor_at = bed(side)
    model = (f"hertz/material {E:.6g} {RESTITUTION} {NU} tangential mindlin NULL "
             f"{tangential_damping_factor():.10g} {FRICTION} damping coeff_restitution")
    return f"""units si
atom_style sphere
boundary p p f
newton off
comm_modify vel yes
read_data {data_path}
pair_style granular
pair_coeff * * {model}
fix floor all wall/gran granular {model} zplane {floor_at:.17g} NULL
fix gravity all gravity 9.81 vector 0 0 -1
fix move all nve/sphere
neighbor {SKIN:.10g} bin
neigh_modify delay 0 every 1 check yes
compute touching all contact/atom
compute contacts all reduce sum c_touching
thermo_style custom step atoms c_contacts
thermo {max(1, steps)}
timestep {dt:.10g}
run {warmup}
run {steps}
"""


def lammps_row(side: int, steps: int, ranks: int, dt: float) -> dict:
    """Time LAMMPS on the bed (RuntimeError when no LAMMPS is found or it fails)."""
    import tempfile

    sys.path.insert(0, str(Path(__file__).parent))
    from lammps_bpm import run_lammps

    with tempfile.TemporaryDirectory(prefix="tibpm_bed_") as folder:
        data = Path(folder) / "bed.data"
        data.write_text(lammps_data(side))
        text = lammps_input(side, steps, max(10, steps // 10), dt, str(data))
        parsed, load, total = run_lammps(text, steps, ranks, timeout=600)
    loop = parsed["loops"][-1]
    rows = [line.split() for line in parsed["log"].splitlines()]
    counts = [r for r in rows if len(r) == 3 and r[0].isdigit() and r[1] == str(loop["atoms"])]
    touching = float(counts[-1][2]) / 2 if counts else float("nan")  # each contact twice
    contacts = bed_contacts(side)
    return {"code": "lammps", "ranks": loop["procs"], "contacts": contacts,
            "contact_steps_per_s": contacts * loop["steps"] / loop["wall_s"],
            "particles": loop["atoms"], "steps": loop["steps"], "dt_s": dt,
            "lammps_contacts_counted": touching,
            "neigh_builds": loop["pct"].get("neigh_builds"),
            "neigh_percent": loop["pct"].get("Neigh"), "pair_percent": loop["pct"].get("Pair"),
            "loadavg": load, "lammps_version": parsed["version"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", type=int, default=46)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--threads", default="1,2", help="tibpm CPU thread counts, one run each")
    ap.add_argument("--ranks", default="1,2", help="LAMMPS MPI rank counts ('' for none)")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--worker", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:  # one tibpm run in this process
        print(json.dumps(tibpm_row(args.side, args.steps, args.worker, args.arch)))
        return
    rows = []
    for threads in [int(t) for t in args.threads.split(",") if t]:
        out = subprocess.run([sys.executable, __file__, "--side", str(args.side), "--steps",
                              str(args.steps), "--arch", args.arch, "--worker", str(threads)],
                             capture_output=True, text=True, check=True)
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
    dt = rows[0]["dt_s"] if rows else None
    for ranks in [int(r) for r in args.ranks.split(",") if r]:
        if dt is None:
            print("LAMMPS skipped: no tibpm row gives the time step", file=sys.stderr)
            break
        try:
            rows.append(lammps_row(args.side, args.steps, ranks, dt))
        except RuntimeError as exc:
            print(f"LAMMPS skipped: {str(exc).splitlines()[0]}", file=sys.stderr)
            break
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{'code':6s} {'ranks':>5s} {'contacts':>9s} {'contact_steps_per_s':>20s} "
          f"{'rebuilds':>8s} {'s/rebuild':>9s} {'s/step':>9s} {'load':>5s}")
    for row in rows:
        per = row.get("rebuild_seconds_each")
        print(f"{row['code']:6s} {row['ranks']:5d} {row['contacts']:9d} "
              f"{row['contact_steps_per_s']:20.3e} {row.get('rebuilds', row.get('neigh_builds')) or 0:8d} "
              f"{per if per is not None else float('nan'):9.4f} "
              f"{row.get('step_seconds', row['contacts'] / row['contact_steps_per_s']):9.4f} "
              f"{row['loadavg']:5.2f}")


if __name__ == "__main__":
    main()
