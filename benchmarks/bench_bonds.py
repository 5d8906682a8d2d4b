#!/usr/bin/env python3
"""Bond throughput of tibpm against LAMMPS BPM on a bonded block (issue 7).

A block of touching spheres on a simple cubic (or fcc) lattice, bonded to its nearest
neighbours, vibrates from a small random velocity. Measured: bond-steps per second =
bonds x steps / wall time of the stepping alone (after compilation and a warm-up, ``ti.sync()``
before the clock stops), best of several timed samples, for

* tibpm, elastic law with all four components (normal, tangential, bending, twisting);
* tibpm, the 4-arm Maxwell law of material 1 with all four components;
* LAMMPS bond_style bpm/rotational on 1 and 2 MPI ranks, the same block
  (``benchmarks/lammps_bpm.py``), when LAMMPS is available,

and the ratio tibpm / LAMMPS for every size. The block is the one of lammps_bpm.py: radius
0.5 mm, density 1000 kg/m^3, bond radius = particle radius, E = 1 MPa, G = E/2.5 (tibpm:
k = E, alpha = G/E = 0.4), dt = 1 us, Gaussian initial velocity of 1 cm/s per component.

Also printed: the bytes of state per bond (``Simulation.bytes_per_bond``), a model of the bytes
moved per bond-step (every byte of bond and particle state read once, and written once where the
step changes it), the memory bandwidth of this machine (numpy copy and triad on as many
threads as cores, arrays larger than the last-level cache) and the fraction of the
bandwidth limit (bandwidth / bytes per bond-step) each law reaches.

Each tibpm size and law runs in its own subprocess (Taichi fields are freed only by ti.reset).

Usage::

    python benchmarks/bench_bonds.py                      # table, 1e4 .. 1e6 bonds
    python benchmarks/bench_bonds.py --json               # the rows as JSON objects
    python benchmarks/bench_bonds.py --arch cuda --no-lammps --json
    python benchmarks/bench_bonds.py --ablate --sizes 1e5 --no-lammps   # gain of each choice
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from benchmarks import lammps_bpm as lb  # noqa: E402  (the shared block definition)

LAWS = ("elastic", "maxwell")


# ---------------------------------------------------------------- machine, bandwidth
def machine() -> dict:
    model = "?"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        m = re.search(r"Model name:\s*(.*)", out)
        model = m.group(1).strip() if m else model
    except OSError:
        pass
    return {"cpu_model": model, "logical_cpus": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform()}


def stream_bandwidth(mib_per_array: int = 512, threads: int | None = None, repeats: int = 5) -> dict:
    """STREAM-like copy (a = b, 16 B per element) and triad (a = b + s c, 24 B per element,
    done as two numpy passes that move 40 B) in GB/s, best of ``repeats``, with the arrays split
    over ``threads`` threads (numpy releases the GIL in these loops). Counted as STREAM does:
    without the write-allocate read."""
    import numpy as np

    threads = threads or os.cpu_count() or 1
    n = mib_per_array * 2 ** 20 // 8
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    parts = [slice(k * n // threads, (k + 1) * n // threads) for k in range(threads)]

    def run(job):
        ts = [threading.Thread(target=job, args=(s,)) for s in parts]
        t0 = time.perf_counter()
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        return time.perf_counter() - t0

    def copy(s):
        np.copyto(a[s], b[s])

    def triad(s):
        np.multiply(c[s], 3.0, out=a[s])
        np.add(a[s], b[s], out=a[s])

    best_copy = min(run(copy) for _ in range(repeats))
    best_triad = min(run(triad) for _ in range(repeats))
    return {"threads": threads, "mib_per_array": mib_per_array,
            "copy_GBps": 16 * n / best_copy / 1e9, "triad_GBps": 40 * n / best_triad / 1e9}


# ---------------------------------------------------------------- bytes moved model
def bytes_moved_per_bond_step(sim) -> float:
    """Compulsory memory traffic of one step per bond: every byte of state read once, and
    written once where the step changes it.

    Bond: history read + written (8 H each), indices (8) and geometry (32) read; gather mode:
    force and torque buffers written (72) and read (72), two CSR entries (8); domains mode: the
    crossing code (4). Particles (per particle, times particles/bond): x, v, w, f, torque read
    and written (5 x 48), radius, inverse mass and inertia (24) and group (4) read."""
    nb, npart = sim.system.n_bonds, sim.system.n_particles
    rot = sim.tangential or sim.moments
    bond = 16 * sim.history_size + 8 + 32
    if sim.accumulate == "gather":
        buf = 8 * (9 if rot else 3)
        bond += 2 * buf + 8
    elif sim.accumulate == "domains":
        bond += 4
    vecs = 5 if rot else 3
    particle = 48 * vecs + 8 + 8 + (8 if rot else 0) + 4
    return bond + particle * npart / nb


# ---------------------------------------------------------------- tibpm worker
def block_system(bonds_target: int, lattice: str):
    import numpy as np

    from tibpm.sample.packing import cubic_lattice, fcc_lattice
    from tibpm.sample.system import build_system

    n, particles, bonds = lb.choose_size(bonds_target, lattice)
    if lattice == "cubic":
        x, r, box = cubic_lattice((n, n, n), lb.RADIUS)
    else:
        x, r, box = fcc_lattice((n, n, n), lb.RADIUS)
    system = build_system(x, r, lb.DENSITY, lb.BOND_CUTOFF_FACTOR, box,
                          radius_mode="fraction", radius_fraction=lb.BOND_RADIUS / lb.RADIUS)
    if system.n_bonds != bonds or system.n_particles != particles:
        print(f"# note: tibpm block {system.n_particles} particles / {system.n_bonds} bonds, "
              f"LAMMPS block {particles} / {bonds}", file=sys.stderr)
    v = np.random.default_rng(lb.SEED).normal(0.0, lb.V_RMS, (system.n_particles, 3))
    v -= v.mean(0)
    return system, v


def make_law(name: str):
    from tibpm.analysis.viscoelastic import MATERIAL_1
    from tibpm.laws import make_law as _make

    if name == "elastic":
        return _make("elastic", {"k": lb.YOUNG})
    if name == "maxwell":
        return _make("maxwell", MATERIAL_1)
    raise ValueError(name)


#: code choices switched away from the default, one at a time (``--ablate``: Simulation keyword
#: arguments and :class:`tibpm.engine.Tuning` fields); "original" is close to the step kernel
#: before issue 7 (atomic adds, one bond per iteration, one launch per step)
ABLATION = [
    ("original", {"accumulate": "atomic", "spin": False}, {"batch": 1, "simd": 0}),
    ("gather (per-bond buffers, spin threads or pool)", {"accumulate": "gather"}, {}),
    ("gather, pool path only", {"accumulate": "gather", "spin": False}, {}),
    ("domains, 2 of them", {}, {"domain_count": 2}),
    ("domains, 8 of them", {}, {"domain_count": 8}),
    ("domains, chunks of 128 bonds", {}, {"domain_chunk": 128}),
    ("domains, chunks of 2048 bonds", {}, {"domain_chunk": 2048}),
    ("no SIMD lanes (batch 8)", {"hist_layout": "bond"}, {"simd": 0}),
    ("SIMD lanes, bond arrays per bond", {}, {"bond_blocks": False}),
    ("atomic adds", {"accumulate": "atomic"}, {}),
    ("hist channel-major", {"hist_layout": "channel"}, {}),
    ("hist 8-bond blocks", {"hist_layout": "block"}, {}),
    ("batch 1 (no SIMD lanes)", {"hist_layout": "bond"}, {"batch": 1, "simd": 0}),
]


def worker(args) -> list[dict]:
    import numpy as np

    from tibpm.runtime import init_taichi

    arch = init_taichi(args.arch, "f64")
    import taichi as ti

    from dataclasses import asdict, replace

    from tibpm.engine import Simulation, Tuning
    from tibpm.mechanics.stable_dt import critical_time_step

    t0 = time.perf_counter()
    system, v0 = block_system(args.bonds, args.lattice)
    law = make_law(args.law)
    alpha = lb.SHEAR_MODULUS / lb.YOUNG
    # stable step of a small block of the same lattice (the bulk limit; the block's is lower)
    small, _ = block_system(2000, args.lattice)
    dt_crit = critical_time_step(small, law, alpha=alpha, tangential=True, moments=True)
    dt = lb.DT
    if dt > 0.5 * dt_crit:
        raise RuntimeError(f"dt = {dt} s is above half the stable step {dt_crit:.3g} s")
    build_s = time.perf_counter() - t0

    base_kw = {"hist_layout": args.hist_layout, "serial_below": args.serial_below}
    if args.accumulate != "auto":
        base_kw["accumulate"] = args.accumulate
    chosen = [v for v in ABLATION
              if not args.variants or any(w in v[0] for w in args.variants.split(","))]
    variants = [("default", {}, {})] + (chosen if args.ablate else [])
    if args.volumetric:  # the term, and the bonds alone on the path the term takes
        variants += [("bonds alone, atomic adds", {"accumulate": "atomic"}, {}),
                     ("volumetric term", {"terms": "volumetric"}, {})]
    sims = []
    for name, kw, tuning in variants:
        kw = {**base_kw, **kw, "tuning": replace(Tuning(), **tuning)}
        if kw.get("terms") == "volumetric":
            from tibpm.engine import NodalVolume, Volumetric

            kind = NodalVolume if args.volumetric_kind == "nodal" else Volumetric
            kw["terms"] = [kind(args.volumetric)]
        t0 = time.perf_counter()
        sim = Simulation(system, law, dt, alpha=alpha, tangential=True, moments=True, **kw)
        if kw.get("terms"):  # a stiff term: its own stable step (the cost per step is the same)
            sim.set_dt(min(dt, 0.5 * sim.term_stable_dt()))
        sim.v.from_numpy(v0)
        sim.step(2)
        ti.sync()
        compile_s = time.perf_counter() - t0
        sims.append((name, sim, asdict(kw["tuning"]), compile_s))
    # warm-up, and steps per sample so that one sample lasts about --sample-s seconds
    sim0 = sims[0][1]
    for _, sim, _, _ in sims:  # calls of several steps: the first calls of the spin and of
        for _ in range(4):     # the pool path compile them (tibpm.engine.Simulation.step)
            sim.step(3)
    ti.sync()
    t0 = time.perf_counter()
    sim0.step(5)
    ti.sync()
    per_step = max((time.perf_counter() - t0) / 5, 1e-7)
    steps = args.steps or int(min(args.max_steps, max(args.min_steps, args.sample_s / per_step)))
    for _, sim, _, _ in sims:
        sim.step(max(5, steps // 5))
    ti.sync()
    rates = [[] for _ in sims]
    walls = [[] for _ in sims]
    for rnd in range(args.samples):  # interleaved, the order rotated: every variant sees
        for kk in range(len(sims)):   # the same machine noise
            k = (kk + rnd) % len(sims)
            sim = sims[k][1]
            t0 = time.perf_counter()
            sim.step(steps)
            ti.sync()
            wall = time.perf_counter() - t0
            walls[k].append(wall)
            rates[k].append(system.n_bonds * steps / wall)
    rows = []
    for k, (name, sim, tuning, compile_s) in enumerate(sims):
        diag = sim.diagnostics()
        if diag["non_finite"] or not math.isfinite(diag["kinetic_energy"]):
            raise RuntimeError(f"non-finite state after the run ({name}): {diag}")
        best = max(rates[k])
        rows.append({
            "code": "tibpm", "law": args.law, "lattice": args.lattice, "bonds": system.n_bonds,
            "particles": system.n_particles, "ranks": 1, "arch": arch,
            "threads": os.cpu_count() if arch == "x64" else None, "variant": name,
            "accumulate": sim.accumulate, "hist_layout": sim.hist_layout,
            "spin": sim.spin_ok, "serial": sim.serial, "tuning": tuning,
            "steps": steps, "samples": args.samples, "timed_steps": steps * args.samples,
            "wall_s": min(walls[k]),
            "bond_steps_per_s": best, "worst_bond_steps_per_s": min(rates[k]),
            "median_bond_steps_per_s": float(np.median(rates[k])),
            "ratio_to_default": best / max(rates[0]),
            "median_ratio_to_default": float(np.median(rates[k]) / np.median(rates[0])),
            "ns_per_bond_step": 1e9 / best,
            "bytes_per_bond": sim.bytes_per_bond(),
            "history_per_bond": sim.history_size,
            "bytes_moved_per_bond_step": bytes_moved_per_bond_step(sim),
            "dt": dt, "dt_crit_estimate": dt_crit, "build_s": build_s, "compile_s": compile_s,
            "loadavg_1min": os.getloadavg()[0],
            "volumetric": any(getattr(t, "name", "") == "volumetric" for t in sim.terms),
            "kinetic_energy_end": diag["kinetic_energy"],
            "peak_rss_mib": peak_rss_mib(),
        })
    return rows


def peak_rss_mib() -> float:
    """This process's memory high-water mark (MiB): the build, Taichi's fields and the steps."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_worker(bonds: int, law: str, args, tree: str | None = None) -> list[dict]:
    """One size and law in a fresh process: this checkout's worker, or (``tree``) the worker
    of another checkout of tibpm (its own script and package: the peer of --peer-tree)."""
    root = os.path.abspath(tree) if tree else ROOT
    script = os.path.join(root, "benchmarks", "bench_bonds.py")
    env = dict(os.environ, PYTHONPATH=root) if tree else None
    cmd = [sys.executable, script, "--worker", "--bonds", str(bonds),
           "--law", law, "--lattice", args.lattice, "--arch", args.arch,
           "--samples", str(args.samples), "--sample-s", str(args.sample_s),
           "--min-steps", str(args.min_steps), "--max-steps", str(args.max_steps),
           "--accumulate", args.accumulate, "--hist-layout", args.hist_layout,
           "--serial-below", str(args.serial_below)]
    if args.steps:
        cmd += ["--steps", str(args.steps)]
    if args.ablate:
        cmd += ["--ablate"]
    if args.volumetric:
        cmd += ["--volumetric", repr(args.volumetric), "--volumetric-kind", args.volumetric_kind]
    if args.variants:
        cmd += ["--variants", args.variants]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=root, env=env)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("[{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"tibpm worker failed ({bonds} bonds, {law}):\n"
                           + (proc.stdout + proc.stderr)[-3000:])
    return json.loads(lines[-1])


# ---------------------------------------------------------------- lammps
def lammps_steps(bonds: int) -> int:
    """Timed steps: about 3e7 bond-steps (roughly 15-30 s at LAMMPS' rate here)."""
    return int(min(3000, max(30, 3e7 / bonds)))


def run_lammps(bonds: int, ranks: int, lattice: str) -> dict | None:
    try:
        return lb.run_lammps_block(bonds, lammps_steps(bonds), ranks, lattice, "rotational")
    except RuntimeError as exc:
        print(f"# LAMMPS skipped ({bonds} bonds, {ranks} ranks): {str(exc).splitlines()[0]}",
              file=sys.stderr)
        return None


# ---------------------------------------------------------------- report
def fmt_table(rows, bw) -> str:
    out = ["| code | law | bonds | ranks/threads | timed steps | bond-steps/s | ns/bond-step | "
           "B/bond state | B/bond-step moved | % of BW limit | vs LAMMPS 1 rank | "
           "vs LAMMPS 2 ranks |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        par = f"{r['ranks']} rank" + ("s" if r["ranks"] > 1 else "")
        if r["code"] == "tibpm":
            par = (f"{r['threads']} threads" if r.get("threads") else r["arch"])
        frac = r.get("bandwidth_fraction")
        out.append(
            f"| {r['code']} | {r['law']} | {r['bonds']} | {par} | {r.get('timed_steps', r['steps'])} | "
            f"{r['bond_steps_per_s']:.3e} | {1e9 / r['bond_steps_per_s']:.1f} | "
            f"{r.get('bytes_per_bond', '') or ''} | "
            f"{('%.0f' % r['bytes_moved_per_bond_step']) if r.get('bytes_moved_per_bond_step') else ''} | "
            f"{('%.0f %%' % (100 * frac)) if frac else ''} | "
            f"{('%.2f' % r['ratio_lammps_1']) if r.get('ratio_lammps_1') else ''} | "
            f"{('%.2f' % r['ratio_lammps_2']) if r.get('ratio_lammps_2') else ''} |")
    return "\n".join(out)


def checks(rows) -> list[str]:
    """The issue's floors, from the rows of this run."""
    lines = []
    t = [r for r in rows if r["code"] == "tibpm"]
    for law, floor in (("elastic", 3.0), ("maxwell", 1.5)):
        for r in t:
            if r["law"] == law and r["bonds"] >= 90_000 and r.get("ratio_lammps_2"):
                ok = r["ratio_lammps_2"] >= floor
                lines.append(f"{law} {r['bonds']} bonds: tibpm / LAMMPS(2 ranks) = "
                             f"{r['ratio_lammps_2']:.2f} (floor {floor}) {'MET' if ok else 'NOT MET'}")
    for law in LAWS:
        lr = sorted((r for r in t if r["law"] == law), key=lambda r: r["bonds"])
        if len(lr) >= 2:
            c = [1e9 / r["bond_steps_per_s"] for r in lr]
            spread = max(c) / min(c) - 1.0
            lines.append(f"{law}: cost per bond-step {min(c):.1f} .. {max(c):.1f} ns from "
                         f"{lr[0]['bonds']} to {lr[-1]['bonds']} bonds, spread {100 * spread:.0f} % "
                         f"(linear within 20 %: {'MET' if spread <= 0.2 else 'NOT MET'})")
    for r in t:
        if r.get("bandwidth_fraction"):
            lines.append(f"{r['law']} {r['bonds']} bonds: {r['bytes_per_bond']} B/bond state, "
                         f"{r['bytes_moved_per_bond_step']:.0f} B moved per bond-step, limit "
                         f"{r['bandwidth_limit_bond_steps_per_s']:.3e} bond-steps/s, reached "
                         f"{100 * r['bandwidth_fraction']:.0f} %")
    return lines


def report(rows, info, bw, ablate) -> None:
    main_rows = [r for r in rows if r.get("variant", "default") == "default"]
    print(f"machine: {info['cpu_model']}, {info['logical_cpus']} logical CPUs; "
          f"python {info['python']}")
    if bw:
        print(f"memory bandwidth (numpy, {bw['threads']} threads, {bw['mib_per_array']} MiB "
              f"arrays): copy {bw['copy_GBps']:.1f} GB/s, triad {bw['triad_GBps']:.1f} GB/s")
    lam_rows = [r for r in rows if r["code"] == "lammps"]
    if lam_rows:
        print(f"LAMMPS {lam_rows[0]['lammps_version']}, bond_style bpm/rotational")
    print(fmt_table(main_rows, bw))
    for line in checks(main_rows):
        print("- " + line)
    volumetric_table(rows)
    if ablate:
        print("\nablation (one code choice switched away from the default, interleaved samples "
              "in one process; best and median ratio to the default):")
        print("| law | bonds | variant | bond-steps/s | x default (best) | x default (median) |")
        print("|---|---:|---|---:|---:|---:|")
        for r in rows:
            if r["code"] == "tibpm" and r.get("variant") != "default":
                print(f"| {r['law']} | {r['bonds']} | {r['variant']} | {r['bond_steps_per_s']:.3e} | "
                      f"{r['ratio_to_default']:.3f} | {r['median_ratio_to_default']:.3f} |")


def volumetric_table(rows) -> None:
    """The volumetric term's cost: its rows beside the bonds alone on the same (atomic) path."""
    t = [r for r in rows if r["code"] == "tibpm"]
    pairs = [(a, b) for a in t for b in t if a["variant"] == "bonds alone, atomic adds"
             and b["variant"] == "volumetric term" and (a["law"], a["bonds"]) == (b["law"], b["bonds"])]
    if not pairs:
        return
    print("\nvolumetric term (interleaved samples in one process; both on the atomic-add path the "
          "term takes; cost per bond-step, whatever the term loops over):")
    print("| law | bonds | volumetric | bond-steps/s | ns/bond-step | term's cost [ns/bond-step] |")
    print("|---|---:|---|---:|---:|---:|")
    for a, b in pairs:
        cost = b["ns_per_bond_step"] - a["ns_per_bond_step"]
        for r, on in ((a, "no"), (b, "yes")):
            print(f"| {r['law']} | {r['bonds']} | {on} | {r['bond_steps_per_s']:.3e} | "
                  f"{r['ns_per_bond_step']:.1f} | {f'{cost:.1f}' if on == 'yes' else ''} |")


def parse_sizes(text: str) -> list[int]:
    return [int(float(s)) for s in text.split(",") if s.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="1e4,1e5,3e5,1e6", help="target bond counts, comma separated")
    ap.add_argument("--laws", default="elastic,maxwell")
    ap.add_argument("--lattice", choices=["cubic", "fcc"], default="cubic")
    ap.add_argument("--arch", default="cpu", choices=["cpu", "cuda", "vulkan", "gpu"])
    ap.add_argument("--ranks", default="1,2", help="LAMMPS MPI ranks, comma separated")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON objects, one a line")
    ap.add_argument("--samples", type=int, default=5,
                    help="timed samples per tibpm variant (best reported, median kept)")
    ap.add_argument("--sample-s", type=float, default=0.4, help="target seconds per sample")
    ap.add_argument("--steps", type=int, default=0, help="fixed steps per sample (default: from --sample-s)")
    ap.add_argument("--rounds", type=int, default=2,
                    help="rounds of (tibpm, LAMMPS) per size; each code keeps its best round")
    ap.add_argument("--min-steps", type=int, default=3)
    ap.add_argument("--max-steps", type=int, default=2000)
    ap.add_argument("--accumulate", choices=["auto", "domains", "atomic", "gather"],
                    default="auto")
    ap.add_argument("--hist-layout", choices=["auto", "bond", "channel", "block"], default="auto")
    ap.add_argument("--serial-below", type=int, default=4000)
    ap.add_argument("--ablate", action="store_true",
                    help="also time each code choice switched away from the default, interleaved "
                         "in the same process (the gain of each)")
    ap.add_argument("--variants", default="",
                    help="with --ablate: only the choices whose name contains one of these "
                         "comma-separated words")
    ap.add_argument("--no-bandwidth", action="store_true")
    ap.add_argument("--volumetric", type=float, default=0.0, metavar="K_PA",
                    help="also time the volumetric term of bulk modulus K_PA (Pa) beside the "
                         "bonds alone on the same path (issue 15)")
    ap.add_argument("--volumetric-kind", choices=["bonds", "nodal"], default="bonds",
                    help="which volumetric term: bonds (LPS dilatation) or nodal (tetrahedra)")
    ap.add_argument("--peer-tree", metavar="DIR",
                    help="another checkout of tibpm (e.g. a worktree of an older commit): its "
                         "worker runs after ours in every round, and the ratios are printed")
    ap.add_argument("--save", metavar="FILE", help="also write the rows as JSON lines to FILE")
    ap.add_argument("--from-json", metavar="FILE",
                    help="print the table and checks of rows saved by --json or --save")
    # worker mode (one size, one law, this process)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--bonds", type=int, default=100_000, help=argparse.SUPPRESS)
    ap.add_argument("--law", default="elastic", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.worker:
        print(json.dumps(worker(args)), flush=True)
        return 0

    if args.from_json:
        rows = [json.loads(ln) for ln in open(args.from_json) if ln.startswith("{")]
        report(rows, rows[0].get("machine", machine()), rows[0].get("stream"), args.ablate
               or any(r.get("variant", "default") != "default" for r in rows))
        return 0

    t_start = time.perf_counter()
    info = machine()
    bw = None if args.no_bandwidth or args.arch != "cpu" else stream_bandwidth()
    bw_GBps = max(bw["copy_GBps"], bw["triad_GBps"]) if bw else None
    sizes, laws = parse_sizes(args.sizes), [s for s in args.laws.split(",") if s]
    ranks_list = [int(r) for r in args.ranks.split(",") if r]
    rows = []
    have_lammps = not args.no_lammps
    if have_lammps:
        try:
            lb.locate_lammps()
        except RuntimeError as exc:
            print(f"# LAMMPS not available: {str(exc)[:200]}", file=sys.stderr)
            have_lammps = False
    for size in sizes:
        # rounds: tibpm (each law) then LAMMPS (each rank count), repeated; each code keeps its
        # best round, so that both get the same chances at a quiet machine
        tib = {law: [] for law in laws}
        peer = {law: [] for law in laws}
        runs = {ranks: [] for ranks in ranks_list}
        for rnd in range(args.rounds):
            for law in laws:
                wrows = run_worker(size, law, args if rnd == 0 else
                                   argparse.Namespace(**{**vars(args), "ablate": False, "volumetric": 0.0}))
                tib[law].append(wrows)
                r = wrows[0]
                print(f"# round {rnd + 1}: tibpm {law} {r['bonds']} bonds: "
                      f"{r['bond_steps_per_s']:.3e} bond-steps/s (median "
                      f"{r['median_bond_steps_per_s']:.3e}, spin threads {r.get('spin', r.get('lanes'))})",
                      file=sys.stderr, flush=True)
                if args.peer_tree:
                    prow = run_worker(size, law, argparse.Namespace(
                        **{**vars(args), "ablate": False, "volumetric": 0.0}),
                        tree=args.peer_tree)[0]
                    peer[law].append(prow["bond_steps_per_s"])
                    print(f"# round {rnd + 1}: peer {law} {prow['bonds']} bonds: "
                          f"{prow['bond_steps_per_s']:.3e} bond-steps/s", file=sys.stderr,
                          flush=True)
                for rv in wrows[1:]:
                    print(f"#   {rv['variant']}: {rv['bond_steps_per_s']:.3e} "
                          f"({rv['ratio_to_default']:.3f} x default, median "
                          f"{rv['median_ratio_to_default']:.3f} x)", file=sys.stderr, flush=True)
            if have_lammps:
                for ranks in ranks_list:
                    lr = run_lammps(size, ranks, args.lattice)
                    if lr:
                        runs[ranks].append(lr)
                        print(f"# round {rnd + 1}: lammps {ranks} ranks {lr['bonds']} bonds: "
                              f"{lr['bond_steps_per_s']:.3e} bond-steps/s", file=sys.stderr,
                              flush=True)
        size_rows = []
        for law in laws:
            best = max(tib[law], key=lambda w: w[0]["bond_steps_per_s"])
            main = {**best[0], "rounds": len(tib[law]),
                    "round_rates": [w[0]["bond_steps_per_s"] for w in tib[law]]}
            size_rows.append(main)
            if peer[law]:
                main["peer_bond_steps_per_s"] = max(peer[law])
                main["ratio_peer"] = main["bond_steps_per_s"] / max(peer[law])
                main["round_ratios_peer"] = [w[0]["bond_steps_per_s"] / q
                                             for w, q in zip(tib[law], peer[law])]
            size_rows += tib[law][0][1:]  # the ablation rows (first round)
        lam = {}
        for ranks, rl in runs.items():
            if rl:
                best = max(rl, key=lambda q: q["bond_steps_per_s"])
                best = {**best, "rounds": len(rl), "variant": "default",
                        "round_rates": [q["bond_steps_per_s"] for q in rl],
                        "worst_bond_steps_per_s": min(q["bond_steps_per_s"] for q in rl)}
                lam[ranks] = best
                size_rows.append(best)
        for r in size_rows:
            if r["code"] == "tibpm":
                for ranks, lr in lam.items():
                    r[f"ratio_lammps_{ranks}"] = r["bond_steps_per_s"] / lr["bond_steps_per_s"]
                if bw_GBps:
                    lim = bw_GBps * 1e9 / r["bytes_moved_per_bond_step"]
                    r["bandwidth_GBps"] = bw_GBps
                    r["bandwidth_limit_bond_steps_per_s"] = lim
                    r["bandwidth_fraction"] = r["bond_steps_per_s"] / lim
        rows += size_rows
    for r in rows:
        r["machine"], r["stream"] = info, bw
    if args.save:
        with open(args.save, "w") as fh:
            for r in rows:
                fh.write(json.dumps(r) + "\n")
    if args.json:
        for r in rows:
            print(json.dumps(r))
        return 0
    report(rows, info, bw, args.ablate)
    if args.peer_tree:
        print(f"\n## against the peer tree {args.peer_tree} (same rounds, interleaved)\n")
        print("| law | bonds | tibpm [bond-steps/s] | peer [bond-steps/s] | best / best | "
              "per round |\n|---|---|---|---|---|---|")
        for r in rows:
            if "ratio_peer" in r:
                rounds = ", ".join(f"{q:.3f}" for q in r["round_ratios_peer"])
                print(f"| {r['law']} | {r['bonds']} | {r['bond_steps_per_s']:.3e} | "
                      f"{r['peer_bond_steps_per_s']:.3e} | {r['ratio_peer']:.3f} | {rounds} |")
    print(f"\n(total benchmark time {time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
