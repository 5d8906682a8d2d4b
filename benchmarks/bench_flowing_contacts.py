"""Benchmark: Hertz–Mindlin contacts in a flow (constant neighbour rebuilds), tibpm against LAMMPS.

    python benchmarks/bench_flowing_contacts.py [--sizes 2e4,1e5] [--steps 2000]
                                                [--warmup 2000] [--threads 1,2] [--ranks 1,2]
                                                [--json FILE]

Prints two markdown tables (speed; the physics check with each run's s/step and, for tibpm,
its launches and check cost) and writes the rows to ``--json`` when given.

The flow: a granular column collapsing on a plane. A block of side × side × height spheres
(height ≈ 4 side; r = 0.5 mm, 2500 kg/m³) on a loose lattice (spacing 1.1 d across, 1.02 d
up), each centre moved by a seeded uniform jitter (±0.04 d across, ±0.005 d up: no two spheres
touch, nothing is symmetric), its lowest layer 0.01 d above a plane floor, in a box 2.5
column widths across, released at rest under gravity
(9.81 m/s²); no bonds, nothing periodic. The layers land one after the other and the column
compacts and starts to spread: particles move half the skin every few steps, so the
neighbour list is rebuilt all the time. E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5 (spheres and
floor), skin 0.2 r, Δt = 0.2 of tibpm's stable contact step: the constants of
benchmarks/bench_contacts.py.

Each code runs ``--warmup`` untimed steps (tibpm compiles there), then ``--steps`` timed
steps in ten equal chunks; between chunks (outside the clock) the touching sphere pairs
(|x_i − x_j| < r_i + r_j, the floor not counted), the centre-of-mass height and the
translational kinetic energy are sampled (LAMMPS: the same at its thermo steps, ``compute
contact/atom``, ``com``, ``ke``). The figures of merit are

    contact_steps_per_s  = mean touching pairs over the 11 samples × steps / timed wall time
    particle_steps_per_s = spheres × steps / timed wall time

(tibpm: wall time of the timed steps; LAMMPS: its own loop time, the sum of the ten runs).
Rebuilds in the timed steps and their cost per step: tibpm's ``NeighbourList.rebuilds`` and
``rebuild_seconds``; LAMMPS's "Neighbor list builds" and its Neigh share of the loop time.
tibpm's rows also give the time of its host rebuild checks (``before_launch``: measure
kernel, host reads; rebuilds excluded) and the number of launches.

The same physics: the centre-of-mass drop from rest and the kinetic energy at the end of the timed
steps are compared between every row and LAMMPS on one rank (a collapsing column is chaotic,
so these coarse measures are compared after a short flow).

tibpm runs once per thread count (``--threads``, a fresh process each, Taichi's CPU threads);
LAMMPS (``pair_style granular``: ``hertz/material E e ν tangential mindlin NULL x_γt μ damping
coeff_restitution``, the floor by ``fix wall/gran`` with the same model, as in
bench_contacts.py) once per rank count (``--ranks``, through mpiexec; LAMMPS found as in
benchmarks/lammps_bpm.py). The ratio column: each row's contact_steps_per_s over LAMMPS's at
its faster rank count for that size in the same run.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from bench_contacts import (DENSITY, E, FRICTION, NU, RADIUS, RESTITUTION, SKIN,  # noqa: E402
                            tangential_damping_factor)

D = 2 * RADIUS
SPACING = np.array([1.1 * D, 1.1 * D, 1.02 * D])  # a loose lattice: x, y, z
JITTER = np.array([0.04 * D, 0.04 * D, 0.005 * D])  # ± per axis, uniform
SEED = 31
G = 9.81
CHUNKS = 10


def column_shape(particles: float) -> tuple[int, int]:
    """(side, height) of the column nearest ``particles`` spheres with height ≈ 4 side."""
    side = max(2, round((particles / 4) ** (1 / 3)))
    return side, max(2, round(particles / side ** 2))


def column(particles: float):
    """Centres (N, 3) m, the box (2, 3) m (2.5 column widths across, centred on the column;
    the column's height and a tenth above), the floor's height (m)."""
    side, height = column_shape(particles)
    rng = np.random.default_rng(SEED)
    ij = np.stack(np.meshgrid(np.arange(side), np.arange(side), np.arange(height),
                              indexing="ij"), -1).reshape(-1, 3).astype(float)
    x = ij * SPACING + rng.uniform(-JITTER, JITTER, ij.shape)
    x[:, 2] += RADIUS + 0.01 * D - x[:, 2].min()
    width = side * SPACING[0]
    box = np.array([[-0.75 * width, -0.75 * width, -2 * RADIUS],
                    [1.75 * width, 1.75 * width, 1.1 * (height * SPACING[2] + RADIUS)]])
    return x, box, 0.0


def touching_pairs(x: np.ndarray, radius: float = RADIUS) -> int:
    from scipy.spatial import cKDTree

    return int(len(cKDTree(x).query_pairs(2 * radius, output_type="ndarray")))


def tibpm_row(particles: float, steps: int, warmup: int, threads: int) -> dict:
    """Time tibpm on the column in this process (Taichi started here with ``threads``)."""
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64", cpu_threads=threads)
    import dataclasses

    import taichi as ti

    from tibpm.engine import ContactMaterial, Contacts, Gravity, Simulation, Wall, Walls
    from tibpm.laws import make_law
    from tibpm.sample.system import build_system

    x, box, floor_at = column(particles)
    system = build_system(x, np.full(len(x), RADIUS), DENSITY, 1.0, box,
                          periodic=(False, False, False))
    empty = np.zeros(0, int)
    system = dataclasses.replace(system, bond_i=empty, bond_j=empty,
                                 rest_length=np.zeros(0), bond_radius=np.zeros(0))
    mat = ContactMaterial(E=E, nu=NU, restitution=RESTITUTION, friction=FRICTION)
    contacts = Contacts(mat, skin=SKIN, max_partners=12)
    floor = Walls([Wall("plane", point=(0.0, 0.0, floor_at), material=mat)], mat)
    sim = Simulation(system, make_law("elastic", {"k": 1e6}), 1e-7,
                     terms=[contacts, floor, Gravity((0, 0, -G))], serial_below=0)
    sim.set_dt(0.2 * sim.term_stable_dt())
    nl = contacts.neighbours
    launches, check_s = [0], [0.0]
    hook = contacts.before_launch

    def timed_hook(s, n):  # the host check before each launch, its rebuilds counted apart
        clock = time.perf_counter()
        out = hook(s, n)
        check_s[0] += time.perf_counter() - clock
        launches[0] += 1
        return out

    contacts.before_launch = timed_hook
    mass = sim.mass

    def sample():
        pos, vel = sim.x.to_numpy(), sim.v.to_numpy()
        return {"contacts": touching_pairs(pos), "z_cm": float(np.average(pos[:, 2],
                                                                          weights=mass)),
                "ke": float(0.5 * np.sum(mass * np.sum(vel * vel, axis=1)))}

    z0 = float(np.average(x[:, 2], weights=mass))
    clock = time.perf_counter()
    sim.step(warmup)  # compiles
    ti.sync()
    warm_s = time.perf_counter() - clock
    samples = [sample()]
    rebuilds, cost, launches[0], check_s[0] = nl.rebuilds, nl.rebuild_seconds, 0, 0.0
    wall, chunk = 0.0, steps // CHUNKS
    for k in range(CHUNKS):
        clock = time.perf_counter()
        sim.step(chunk if k < CHUNKS - 1 else steps - chunk * (CHUNKS - 1))
        ti.sync()
        wall += time.perf_counter() - clock
        samples.append(sample())
    timed_rebuilds = nl.rebuilds - rebuilds
    timed_cost = nl.rebuild_seconds - cost
    mean_contacts = float(np.mean([s["contacts"] for s in samples]))
    threads = int(getattr(ti.lang.impl.current_cfg(), "cpu_max_num_threads", 1) or 1)
    return {"code": "tibpm", "ranks": threads, "particles": int(system.n_particles),
            "steps": steps, "warmup": warmup, "dt_s": sim.dt, "wall_s": wall,
            "mean_contacts": mean_contacts,
            "contact_steps_per_s": mean_contacts * steps / wall,
            "particle_steps_per_s": system.n_particles * steps / wall,
            "rebuilds": timed_rebuilds, "rebuild_s": timed_cost,
            "rebuild_ms_per_step": 1e3 * timed_cost / steps,
            "launches": launches[0], "check_s": check_s[0] - timed_cost,
            "warmup_s": warm_s, "z_cm0": z0, "samples": samples,
            "path": "serial" if sim.serial else "pool", "loadavg": os.getloadavg()[0]}


def lammps_data(particles: float) -> str:
    """The column as a LAMMPS data file (atom_style sphere: id type diameter density x y z)."""
    x, box, _ = column(particles)
    lines = ["tibpm collapsing column", "", f"{len(x)} atoms", "1 atom types",
             f"{box[0, 0]:.17g} {box[1, 0]:.17g} xlo xhi",
             f"{box[0, 1]:.17g} {box[1, 1]:.17g} ylo yhi",
             f"{box[0, 2]:.17g} {box[1, 2]:.17g} zlo zhi", "", "Atoms # sphere", ""]
    lines += [f"{k + 1} 1 {2 * RADIUS:.17g} {DENSITY:.17g} {p[0]:.17g} {p[1]:.17g} {p[2]:.17g}"
              for k, p in enumerate(x)]
    return "\n".join(lines) + "\n"


def lammps_input(particles: float, steps: int, warmup: int, dt: float, data_path: str,
                 ranks: int) -> str:
    """The LAMMPS input of the same column (units si): a warm-up run, then ten timed runs."""
    _, _, floor_at = column(particles)
    model = (f"hertz/material {E:.6g} {RESTITUTION} {NU} tangential mindlin NULL "
             f"{tangential_damping_factor():.10g} {FRICTION} damping coeff_restitution")
    chunk = steps // CHUNKS
    runs = "\n".join(f"run {chunk if k < CHUNKS - 1 else steps - chunk * (CHUNKS - 1)}"
                     for k in range(CHUNKS))
    return f"""units si
atom_style sphere
boundary f f f
newton off
comm_modify vel yes
read_data {data_path}
pair_style granular
pair_coeff * * {model}
fix floor all wall/gran granular {model} zplane {floor_at:.17g} NULL
fix gravity all gravity {G} vector 0 0 -1
fix move all nve/sphere
neighbor {SKIN:.10g} bin
neigh_modify delay 0 every 1 check yes
compute touching all contact/atom
compute contacts all reduce sum c_touching
compute cm all com
thermo_style custom step atoms c_contacts c_cm[3] ke
thermo_modify norm no lost error
thermo_modify format float %.17g
thermo {chunk}
timestep {dt:.17g}
{"balance 1.0 shift xyz 20 1.0" if ranks > 1 else ""}
run {warmup}
{runs}
"""


def lammps_row(particles: float, steps: int, warmup: int, ranks: int, dt: float) -> dict:
    """Time LAMMPS on the column (RuntimeError when no LAMMPS is found or it fails)."""
    import tempfile

    from lammps_bpm import run_lammps

    chunk = steps // CHUNKS
    last = steps - chunk * (CHUNKS - 1)
    with tempfile.TemporaryDirectory(prefix="tibpm_column_") as folder:
        data = Path(folder) / "column.data"
        data.write_text(lammps_data(particles))
        text = lammps_input(particles, steps, warmup, dt, str(data), ranks)
        parsed, load, _ = run_lammps(text, last, ranks, timeout=900)
    loops = parsed["loops"][1:]  # the timed runs
    wall = sum(lp["wall_s"] for lp in loops)
    neigh_s = sum(lp["wall_s"] * lp["pct"].get("Neigh", 0.0) / 100 for lp in loops)
    builds = sum(lp["pct"].get("neigh_builds", 0) for lp in loops)
    n = loops[-1]["atoms"]
    rows = [line.split() for line in parsed["log"].splitlines()]
    thermo = {}
    for r in rows:  # step atoms contacts z_cm ke
        if len(r) == 5 and r[0].isdigit() and r[1] == str(n):
            thermo[int(r[0])] = r
    at = [warmup + k * chunk for k in range(CHUNKS)] + [warmup + steps]
    samples = [{"contacts": float(thermo[s][2]) / 2, "z_cm": float(thermo[s][3]),
                "ke": float(thermo[s][4])} for s in at]
    mean_contacts = float(np.mean([s["contacts"] for s in samples]))
    x, _, _ = column(particles)
    return {"code": "lammps", "ranks": loops[-1]["procs"], "particles": n, "steps": steps,
            "warmup": warmup, "dt_s": dt, "wall_s": wall, "mean_contacts": mean_contacts,
            "contact_steps_per_s": mean_contacts * steps / wall,
            "particle_steps_per_s": n * steps / wall,
            "rebuilds": builds, "rebuild_s": neigh_s,
            "rebuild_ms_per_step": 1e3 * neigh_s / steps,
            "pair_percent": float(np.mean([lp["pct"].get("Pair", 0.0) for lp in loops])),
            "z_cm0": float(np.mean(x[:, 2])), "samples": samples,
            "loadavg": load, "lammps_version": parsed["version"]}


def add_ratios(rows: list) -> None:
    """ratio: contact_steps_per_s over LAMMPS's best for the same size; the physics check
    against LAMMPS on its fewest ranks."""
    for row in rows:
        peers = [r for r in rows if r["code"] == "lammps" and r["particles"] == row["particles"]]
        if not peers:
            continue
        best = max(r["contact_steps_per_s"] for r in peers)
        row["ratio_to_lammps_best"] = row["contact_steps_per_s"] / best
        ref = min(peers, key=lambda r: r["ranks"])
        drop, ref_drop = (row["z_cm0"] - row["samples"][-1]["z_cm"],
                          ref["z_cm0"] - ref["samples"][-1]["z_cm"])
        row["z_cm_drop_m"] = drop
        row["z_cm_drop_rel_diff"] = drop / ref_drop - 1
        row["ke_rel_diff"] = row["samples"][-1]["ke"] / ref["samples"][-1]["ke"] - 1
        row["contacts_rel_diff"] = row["mean_contacts"] / ref["mean_contacts"] - 1


def markdown(rows: list) -> str:
    head = ("| code | ranks/threads | spheres | steps | rebuilds | rebuild ms/step | "
            "mean contacts | contact_steps_per_s | particle_steps_per_s | "
            "ratio tibpm/LAMMPS-best |\n|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in rows:
        ratio = r.get("ratio_to_lammps_best")
        lines.append(f"| {r['code']} | {r['ranks']} | {r['particles']} | {r['steps']} | "
                     f"{r['rebuilds']} | {r['rebuild_ms_per_step']:.2f} | "
                     f"{r['mean_contacts']:.0f} | {r['contact_steps_per_s']:.3g} | "
                     f"{r['particle_steps_per_s']:.3g} | "
                     f"{'' if ratio is None else f'{ratio:.2f}'} |")
    lines += ["", "| code | ranks/threads | spheres | z_cm drop (m) | vs LAMMPS 1 rank | "
              "KE at end (J) | vs LAMMPS 1 rank | mean contacts vs LAMMPS 1 rank | "
              "s/step | tibpm launches | tibpm check ms/step | load |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "z_cm_drop_m" not in r:
            continue
        tib = r["code"] == "tibpm"
        check = f"{1e3 * r['check_s'] / r['steps']:.2f}" if tib else ""
        lines.append(f"| {r['code']} | {r['ranks']} | {r['particles']} | "
                     f"{r['z_cm_drop_m']:.4e} | {100 * r['z_cm_drop_rel_diff']:+.2f} % | "
                     f"{r['samples'][-1]['ke']:.4e} | {100 * r['ke_rel_diff']:+.2f} % | "
                     f"{100 * r['contacts_rel_diff']:+.2f} % | {r['wall_s'] / r['steps']:.4f} | "
                     f"{r['launches'] if tib else ''} | "
                     f"{check} | "
                     f"{r['loadavg']:.2f} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="2e4,1e5", help="spheres per column, comma-separated")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=2000)
    ap.add_argument("--threads", default="1,2", help="tibpm CPU thread counts, one run each")
    ap.add_argument("--ranks", default="1,2", help="LAMMPS MPI rank counts ('' for none)")
    ap.add_argument("--json", default=None, help="write the rows to this JSON file")
    ap.add_argument("--worker", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:  # one tibpm run in this process
        print(json.dumps(tibpm_row(float(args.sizes), args.steps, args.warmup, args.worker)))
        return
    rows = []
    for size in [float(s) for s in args.sizes.split(",") if s]:
        dt = None
        for threads in [int(t) for t in args.threads.split(",") if t]:
            out = subprocess.run([sys.executable, __file__, "--sizes", repr(size), "--steps",
                                  str(args.steps), "--warmup", str(args.warmup),
                                  "--worker", str(threads)],
                                 capture_output=True, text=True)
            if out.returncode:
                sys.exit(f"tibpm run failed:\n{out.stderr[-3000:]}")
            rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
            dt = rows[-1]["dt_s"]
            print(f"# tibpm {threads} threads, {rows[-1]['particles']} spheres: "
                  f"{rows[-1]['wall_s']:.1f} s", file=sys.stderr)
        for ranks in [int(r) for r in args.ranks.split(",") if r]:
            if dt is None:
                print("LAMMPS skipped: no tibpm row gives the time step", file=sys.stderr)
                break
            try:
                rows.append(lammps_row(size, args.steps, args.warmup, ranks, dt))
            except RuntimeError as exc:
                print(f"LAMMPS skipped: {str(exc).splitlines()[0]}", file=sys.stderr)
                break
            print(f"# lammps {ranks} ranks, {rows[-1]['particles']} spheres: "
                  f"{rows[-1]['wall_s']:.1f} s", file=sys.stderr)
    add_ratios(rows)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    print(markdown(rows))


if __name__ == "__main__":
    main()
