#!/usr/bin/env python3
"""LAMMPS BPM reference throughput for the bonded-block benchmark (issue 7).

Builds, in LAMMPS, a block of bonded spheres on a simple cubic (or fcc)
lattice, lets it vibrate from a small random velocity, and times the
stepping alone.  The figure of merit is

    bond_steps_per_s = bonds * steps / loop_time

where loop_time is LAMMPS's own "Loop time of X on N procs for M steps"
of the timed ``run`` (a warm-up ``run`` precedes it; setup, bond
creation and neighbour builds are outside the timed loop).

LAMMPS runs in a subprocess (the ``lmp`` executable shipped in the PyPI
``lammps`` wheel, started through ``mpiexec`` from the PyPI ``mpich``
wheel for several ranks), so the caller need not have lammps installed.
The lammps-capable interpreter is found as: ``$TIBPM_LAMMPS_PYTHON``,
else ``sys.executable`` if it can import lammps, else
``.lmp-venv/bin/python`` in the repository root (ignored by git).  Set it up with::

    python3 -m venv .lmp-venv
    .lmp-venv/bin/pip install lammps mpich numpy

Usage::

    python benchmarks/lammps_bpm.py --bonds 100000 --steps 200 --json
    python benchmarks/lammps_bpm.py --bonds 100000 --steps 200 --ranks 2 --json
    python benchmarks/lammps_bpm.py --sweep            # the baseline table

From another script::

    from benchmarks.lammps_bpm import run_lammps_block   # or importlib
    r = run_lammps_block(100_000, 200, ranks=1)        # RuntimeError if no LAMMPS

Model (all in ``units si``) -- make tibpm's block equal to this:

* spheres of radius RADIUS, density DENSITY, on a lattice whose nearest-
  neighbour spacing equals the diameter (touching spheres); sc: n^3
  particles and 3 n^2 (n-1) bonds; fcc: cubic cell a = sqrt(2) d.
* bonds between every pair closer than BOND_CUTOFF_FACTOR * diameter
  (``create_bonds many``), reference state = initial geometry.
* bond cross-section radius = particle radius (A = pi r^2,
  I = pi r^4 / 4, J = pi r^4 / 2, L = d), E = YOUNG, G = E / (2 (1 + nu)):
    k_r = E A / L   (normal, N/m)
    k_s = G A / L   (tangential, N/m)
    k_t = G J / L   (twisting, N m / rad)
    k_b = E I / L   (bending, N m / rad)
  no damping (all gammas 0), no breaking (``break no`` and critical
  forces/torques of 1e30 that can never be reached).
* law "bpm/rotational": atom_style bpm/sphere, bond_style bpm/rotational,
  fix nve/bpm/sphere.  law "bpm/spring" (tibpm's "elastic-normal"):
  atom_style bond (point masses of the same mass), bond_style bpm/spring
  with k = k_r, fix nve.
* time step DT (about 1/16 of the estimated stability limit), initial
  random Gaussian velocity of V_RMS per component, zero total momentum
  and angular momentum.
* no pair forces: ``pair_style zero`` only while the bonds are created,
  then ``pair_style none`` -- the cheapest legal choice, so bonds
  dominate the loop (no neighbour list at all).  ``special_bonds lj 0 1 1
  coul 0 1 1`` (legal because bonds cannot break; it would also drop
  bonded pairs from any neighbour list).  ``newton on`` (each bond
  computed once, also across ranks; newton bond off is only required when
  bonds can break without pair overlay).
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

# ---------------------------------------------------------------- model
RADIUS = 0.5e-3            # m
DIAMETER = 2.0 * RADIUS    # m, = nearest-neighbour lattice spacing
DENSITY = 1000.0           # kg/m^3
MASS = DENSITY * 4.0 / 3.0 * math.pi * RADIUS ** 3   # 5.236e-7 kg
MOMENT_OF_INERTIA = 0.4 * MASS * RADIUS ** 2          # solid sphere
YOUNG = 1.0e6              # Pa, E-like bond modulus
POISSON = 0.25
SHEAR_MODULUS = YOUNG / (2.0 * (1.0 + POISSON))      # 4e5 Pa
BOND_RADIUS = RADIUS       # bond cross-section radius
BOND_LENGTH = DIAMETER
BOND_AREA = math.pi * BOND_RADIUS ** 2
BOND_I = math.pi * BOND_RADIUS ** 4 / 4.0
BOND_J = 2.0 * BOND_I
K_NORMAL = YOUNG * BOND_AREA / BOND_LENGTH           # 785.4 N/m
K_SHEAR = SHEAR_MODULUS * BOND_AREA / BOND_LENGTH    # 314.2 N/m
K_TWIST = SHEAR_MODULUS * BOND_J / BOND_LENGTH       # 3.93e-5 N m/rad
K_BEND = YOUNG * BOND_I / BOND_LENGTH                # 4.91e-5 N m/rad
GAMMA_N = GAMMA_S = GAMMA_R = GAMMA_T = 0.0          # no damping
BREAK_HUGE = 1.0e30        # critical force/torque/strain, never reached
BOND_CUTOFF_FACTOR = 1.05  # bonds between pairs closer than 1.05 d
DT = 1.0e-6                # s; sqrt(m/k_r) = 2.6e-5 s, est. dt_crit ~ 1.6e-5 s
V_RMS = 1.0e-2             # m/s per component, initial random velocity
SEED = 4928459
SKIN = 0.1 * DIAMETER      # neighbour skin (no rebuild happens in practice)
COMM_CUTOFF = 2.0 * DIAMETER  # ghost cutoff; LAMMPS' bond estimate is 1.6 d
BOLTZMANN_SI = 1.380649e-23

LAWS = {"rotational": "bpm/rotational", "spring": "bpm/spring"}
# the matching tibpm law label, for the comparison table
TIBPM_LAW = {"rotational": "bpm-rotational", "spring": "elastic-normal"}
DEFAULT_VENV_PYTHON = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                   ".lmp-venv", "bin", "python")


# ---------------------------------------------------------------- sizes
def cubic_bonds(n: int) -> int:
    return 3 * n * n * (n - 1)


def fcc_counts(m: int) -> tuple[int, int]:
    """(particles, bonds) of the fcc block of m cubic cells a side as built
    below: half-lattice points (i, j, k), 0 <= i, j, k < 2m, i+j+k even."""
    s = 2 * m
    # points with even coordinate sum in an s^3 grid
    evens = (s // 2 + s % 2)
    odds = s // 2
    particles = evens ** 3 + 3 * evens * odds ** 2 if s % 2 else s ** 3 // 2
    # nearest neighbours: (+-1, +-1, 0) and permutations -> 6 directions,
    # each with (s-1)^2 s candidate pairs; half of them start on even sum
    # points when s is even (always here since s = 2m).
    bonds = 6 * ((s - 1) ** 2 * s) // 2
    return particles, bonds


def choose_size(bonds_target: int, lattice: str) -> tuple[int, int, int]:
    """Lattice size whose bond count is nearest the target:
    (n, particles, bonds); n = particles a side (sc) or cells a side (fcc)."""
    best = None
    for n in range(2, 400):
        if lattice == "cubic":
            p, b = n ** 3, cubic_bonds(n)
        else:
            p, b = fcc_counts(n)
        key = abs(b - bonds_target)
        if best is None or key < best[0]:
            best = (key, n, p, b)
        if b > 2 * bonds_target:
            break
    return best[1], best[2], best[3]


# ---------------------------------------------------------------- input
def make_input(n: int, lattice: str, style: str, steps: int, warmup: int,
               ranks: int) -> str:
    law = LAWS[style]
    d = DIAMETER
    if lattice == "cubic":
        lat = f"lattice sc {d:.10g}"
        lo, hi = -0.5, n - 0.5            # n atoms a side, spacing d
        per_atom_bonds, per_atom_special = 6, 8
    elif lattice == "fcc":
        lat = f"lattice fcc {math.sqrt(2.0) * d:.10g}"
        lo, hi = -0.25, n - 0.25          # 2n half-layers a side
        per_atom_bonds, per_atom_special = 12, 16
    else:
        raise ValueError(f"lattice must be 'cubic' or 'fcc', not {lattice!r}")
    margin = 2.0
    temp = MASS * V_RMS ** 2 / BOLTZMANN_SI   # 1/2 m <v_x^2> = 1/2 kT
    if style == "rotational":
        atom = ["atom_style bpm/sphere"]
        props = [f"set type 1 diameter {d:.10g}",
                 f"set type 1 density {DENSITY:.10g}"]
        bond = [f"bond_style {law} break no smooth no",
                "bond_coeff 1 " + " ".join(f"{v:.10g}" for v in (
                    K_NORMAL, K_SHEAR, K_TWIST, K_BEND,
                    BREAK_HUGE, BREAK_HUGE, BREAK_HUGE, BREAK_HUGE,
                    GAMMA_N, GAMMA_S, GAMMA_R, GAMMA_T))]
        fix = "fix integ all nve/bpm/sphere"
    elif style == "spring":
        atom = ["atom_style bond"]
        props = [f"mass 1 {MASS:.10g}"]
        bond = [f"bond_style {law} break no smooth no",
                f"bond_coeff 1 {K_NORMAL:.10g} {BREAK_HUGE:.10g} {GAMMA_N:.10g}"]
        fix = "fix integ all nve"
    else:
        raise ValueError(f"style must be 'rotational' or 'spring', not {style!r}")
    lines = [
        "# tibpm issue 7: LAMMPS BPM bonded-block throughput",
        "units si",
        "dimension 3",
        "boundary f f f",
        *atom,
        "newton on",
        f"comm_modify vel yes cutoff {COMM_CUTOFF:.10g}",
        "atom_modify sort 0 0.0",
        lat,
        f"region box block {lo - margin} {hi + margin} {lo - margin} "
        f"{hi + margin} {lo - margin} {hi + margin}",
        f"create_box 1 box bond/types 1 extra/bond/per/atom {per_atom_bonds} "
        f"extra/special/per/atom {per_atom_special}",
        f"region blk block {lo} {hi} {lo} {hi} {lo} {hi}",
        "create_atoms 1 region blk",
        *props,
        # a pair cutoff is needed only for create_bonds' neighbour list
        f"pair_style zero {BOND_CUTOFF_FACTOR * d:.10g}",
        "pair_coeff * *",
        f"neighbor {SKIN:.10g} bin",
        "neigh_modify every 1 delay 0 check yes",
        "special_bonds lj 0 1 1 coul 0 1 1",
        *bond,
        f"create_bonds many all all 1 0.0 {BOND_CUTOFF_FACTOR * d:.10g}",
        "pair_style none",
        f"velocity all create {temp:.10g} {SEED} dist gaussian mom yes rot yes loop geom",
        fix,
        f"timestep {DT:.10g}",
        "thermo_style custom step time ke bonds",
        f"thermo {max(1, steps)}",
    ]
    if ranks > 1:
        lines.append("balance 1.0 shift xyz 20 1.0")
    lines += [
        "print 'TIBPM_PHASE warmup'",
        f"run {warmup}",
        "print 'TIBPM_PHASE timed'",
        f"run {steps}",
        "print 'TIBPM_PHASE done'",
    ]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- locate
_PROBE = r"""
import json, os, sys
try:
    from importlib import metadata
except ImportError:
    import importlib_metadata as metadata
import importlib.util
spec = importlib.util.find_spec("lammps")
if spec is None:
    print(json.dumps({"ok": False})); sys.exit(0)
pkg = os.path.dirname(spec.origin)
exe = os.path.join(pkg, "lmp")
libdirs = []
try:
    for p in metadata.files("mpich") or []:
        if "libmpi.so" in str(p):
            libdirs.append(str(p.locate().parent)); break
except Exception:
    pass
print(json.dumps({"ok": True, "pkg": pkg,
                  "exe": exe if os.path.isfile(exe) and os.access(exe, os.X_OK) else None,
                  "libdirs": libdirs}))
"""


def _lammps_candidates() -> list[str]:
    cands = []
    env = os.environ.get("TIBPM_LAMMPS_PYTHON")
    if env:
        cands.append(env)
    if importlib.util.find_spec("lammps") is not None:
        cands.append(sys.executable)
    cands.append(DEFAULT_VENV_PYTHON)
    return cands


def locate_lammps() -> dict:
    """Find a lammps-capable python and the LAMMPS executable / MPI launcher.
    Raises RuntimeError (with what was tried) if none works."""
    tried = []
    for py in _lammps_candidates():
        if not (os.path.isfile(py) and os.access(py, os.X_OK)):
            tried.append(f"{py}: not an executable file")
            continue
        try:
            out = subprocess.run([py, "-c", _PROBE], capture_output=True,
                                 text=True, timeout=60)
            info = json.loads(out.stdout.strip().splitlines()[-1])
        except Exception as exc:  # noqa: BLE001 - report and try the next
            tried.append(f"{py}: probe failed ({exc})")
            continue
        if not info.get("ok"):
            tried.append(f"{py}: cannot import lammps")
            continue
        bindir = os.path.dirname(py)
        mpiexec = None
        for name in ("mpiexec", "mpirun"):
            cand = os.path.join(bindir, name)
            if os.path.isfile(cand) and os.access(cand, os.X_OK):
                mpiexec = cand
                break
        if mpiexec is None:
            mpiexec = shutil.which("mpiexec") or shutil.which("mpirun")
        libdirs = list(info.get("libdirs") or [])
        venv_lib = os.path.join(os.path.dirname(bindir), "lib")
        if os.path.exists(os.path.join(venv_lib, "libmpi.so.12")) and venv_lib not in libdirs:
            libdirs.append(venv_lib)
        return {"python": py, "exe": info.get("exe"), "pkg": info["pkg"],
                "libdirs": libdirs, "mpiexec": mpiexec}
    raise RuntimeError("no LAMMPS found for the BPM benchmark; tried: "
                       + "; ".join(tried)
                       + ". Install with (repository root): python3 -m venv .lmp-venv && "
                       ".lmp-venv/bin/pip install lammps mpich numpy, "
                       "or set TIBPM_LAMMPS_PYTHON to a python that imports lammps")


# ---------------------------------------------------------------- parse
_LOOP_RE = re.compile(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")
_SECTION_RE = re.compile(r"^(Pair|Bond|Neigh|Comm|Output|Modify|Other)\s*\|(.*)$")


def parse_log(text: str) -> dict:
    loops = []
    blocks = text.split("Loop time of ")
    for blk in blocks[1:]:
        m = _LOOP_RE.match("Loop time of " + blk)
        if not m:
            continue
        sections = {}
        for line in blk.splitlines():
            s = _SECTION_RE.match(line.strip())
            if s:
                cols = [c.strip() for c in s.group(2).split("|")]
                try:
                    sections[s.group(1)] = float(cols[-1])   # %total
                except ValueError:
                    pass
            if line.startswith("Neighbor list builds"):
                sections["neigh_builds"] = int(line.split("=")[1])
        loops.append({"wall_s": float(m.group(1)), "procs": int(m.group(2)),
                      "steps": int(m.group(3)), "atoms": int(m.group(4)),
                      "pct": sections})
    added = [int(x) for x in re.findall(r"Added (\d+) bonds", text)]
    ver = re.search(r"^LAMMPS \((.*)\)\s*$", text, re.M)
    bonds_thermo = None
    # last thermo row of the timed run: "step time ke bonds"
    rows = re.findall(r"^\s*(\d+)\s+([0-9.eE+-]+)\s+([0-9.eE+-]+)\s+(\d+)\s*$", text, re.M)
    if rows:
        bonds_thermo = int(rows[-1][3])
    return {"loops": loops, "bonds_added": sum(added) if added else None,
            "bonds_final": bonds_thermo,
            "version": ver.group(1) if ver else None}


# ---------------------------------------------------------------- run
def run_lammps(text: str, steps: int, ranks: int = 1, timeout: float = 1800.0,
               keep_dir: str | None = None) -> tuple[dict, float, float]:
    """Run the LAMMPS input ``text`` on ``ranks`` MPI ranks in a temporary folder (kept in
    ``keep_dir`` when given); its log must hold at least two loops, one of ``steps`` steps.
    Returns (:func:`parse_log` of the log plus its text as "log", the 1-min load average
    before, the process wall time s). Raises RuntimeError if LAMMPS is missing or fails."""
    loc = locate_lammps()
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"
    if loc["libdirs"]:
        env["LD_LIBRARY_PATH"] = ":".join(
            loc["libdirs"] + ([env["LD_LIBRARY_PATH"]] if env.get("LD_LIBRARY_PATH") else []))

    tmp = keep_dir or tempfile.mkdtemp(prefix="tibpm_lmp_")
    os.makedirs(tmp, exist_ok=True)
    inp = os.path.join(tmp, "in.lammps")
    log = os.path.join(tmp, "log.lammps")
    with open(inp, "w") as f:
        f.write(text)
    if loc["exe"]:
        cmd = [loc["exe"], "-in", inp, "-log", log, "-screen", "none", "-nocite"]
    else:  # no executable in the package: drive liblammps from its python
        drv = ("import sys; from lammps import lammps; "
               "l = lammps(cmdargs=['-log', sys.argv[2], '-screen', 'none', '-nocite']); "
               "l.file(sys.argv[1]); l.close()")
        cmd = [loc["python"], "-c", drv, inp, log]
    if ranks > 1:
        if not loc["mpiexec"]:
            raise RuntimeError("no mpiexec found for a multi-rank LAMMPS run "
                               "(pip install mpich into the LAMMPS venv)")
        cmd = [loc["mpiexec"], "-n", str(ranks)] + cmd
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:
        raise RuntimeError(f"LAMMPS timed out after {timeout} s: {' '.join(cmd)}") from exc
    total = time.perf_counter() - t0
    logtext = open(log).read() if os.path.exists(log) else ""
    parsed = parse_log(logtext)
    timed = [lp for lp in parsed["loops"] if lp["steps"] == steps]
    if proc.returncode != 0 or len(parsed["loops"]) < 2 or not timed:
        tail = (logtext or proc.stdout + proc.stderr)[-3000:]
        raise RuntimeError(f"LAMMPS run failed (rc={proc.returncode}, "
                           f"cmd={' '.join(cmd)}, dir={tmp}):\n{tail}")
    if keep_dir is None:
        shutil.rmtree(tmp, ignore_errors=True)
    parsed["log"] = logtext
    return parsed, load_before, total


def run_lammps_block(bonds_target: int, steps: int, ranks: int = 1,
                     lattice: str = "cubic", style: str = "rotational",
                     warmup: int | None = None, timeout: float = 1800.0,
                     keep_dir: str | None = None) -> dict:
    """Build and time a LAMMPS BPM block; see the module docstring.

    Returns {"code": "lammps", "law": "bpm/rotational"|"bpm/spring",
    "bonds", "particles", "ranks", "steps", "wall_s", "bond_steps_per_s",
    ...extras}.  wall_s is LAMMPS's loop time of the timed run.
    Raises RuntimeError if LAMMPS is not available or the run fails."""
    if style not in LAWS:
        raise ValueError(f"style must be one of {sorted(LAWS)}")
    if lattice not in ("cubic", "fcc"):
        raise ValueError("lattice must be 'cubic' or 'fcc'")
    if steps < 1 or ranks < 1:
        raise ValueError("steps and ranks must be >= 1")
    n, particles, bonds_pred = choose_size(bonds_target, lattice)
    if warmup is None:
        warmup = max(10, steps // 10)
    text = make_input(n, lattice, style, steps, warmup, ranks)
    parsed, load_before, total = run_lammps(text, steps, ranks, timeout, keep_dir)
    lp = parsed["loops"][-1]
    bonds = parsed["bonds_added"] or bonds_pred
    if parsed["bonds_final"] is not None and parsed["bonds_final"] != bonds:
        raise RuntimeError(f"bond count changed during the run: "
                           f"{bonds} -> {parsed['bonds_final']}")
    if lp["atoms"] != particles or bonds != bonds_pred:
        raise RuntimeError(f"LAMMPS block differs from the planned one: "
                           f"{lp['atoms']} atoms / {bonds} bonds vs "
                           f"{particles} / {bonds_pred}")
    wall = lp["wall_s"]
    return {
        "code": "lammps",
        "law": LAWS[style],
        "tibpm_law": TIBPM_LAW[style],
        "lattice": lattice,
        "bonds": bonds,
        "particles": lp["atoms"],
        "ranks": lp["procs"],
        "steps": lp["steps"],
        "warmup_steps": warmup,
        "wall_s": wall,
        "bond_steps_per_s": bonds * lp["steps"] / wall if wall > 0 else float("inf"),
        "bond_pct": lp["pct"].get("Bond"),
        "comm_pct": lp["pct"].get("Comm"),
        "neigh_builds": lp["pct"].get("neigh_builds"),
        "process_wall_s": total,
        "loadavg_1min_before": load_before,   # the machine is shared: noise hint
        "lammps_version": parsed["version"],
        "dt": DT,
    }


# ---------------------------------------------------------------- cli
def _machine() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = re.search(r"Model name:\s*(.*)", out)
        return f"{model.group(1).strip() if model else '?'}, {os.cpu_count()} logical CPUs"
    except OSError:
        return f"?, {os.cpu_count()} logical CPUs"


# timed steps per (style, size): loops of roughly 2-10 s each on this machine
SWEEP_STEPS = {"rotational": {10_000: 2000, 100_000: 300, 1_000_000: 50},
               "spring": {10_000: 20_000, 100_000: 3000, 1_000_000: 400}}


def sweep(repeats: int, styles, sizes, ranks_list, lattice: str) -> list[dict]:
    rows = []
    for style in styles:
        for size in sizes:
            steps = SWEEP_STEPS[style].get(size, max(20, int(5e6 // size)))
            for ranks in ranks_list:
                runs = []
                for _ in range(repeats):
                    runs.append(run_lammps_block(size, steps, ranks, lattice, style))
                    print(json.dumps(runs[-1]), file=sys.stderr, flush=True)
                rates = [r["bond_steps_per_s"] for r in runs]
                best = max(rates)
                rows.append({**max(runs, key=lambda r: r["bond_steps_per_s"]),
                             "repeats": repeats, "best": best, "worst": min(rates),
                             "spread_pct": 100.0 * (best - min(rates)) / best})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bonds", type=int, default=100_000, help="target bond count")
    ap.add_argument("--steps", type=int, default=200, help="timed steps")
    ap.add_argument("--warmup", type=int, default=None, help="warm-up steps (default steps/10, >= 10)")
    ap.add_argument("--ranks", type=int, default=1, help="MPI ranks")
    ap.add_argument("--lattice", choices=["cubic", "fcc"], default="cubic")
    ap.add_argument("--style", choices=sorted(LAWS), default="rotational")
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    ap.add_argument("--keep", metavar="DIR", help="keep input and log in DIR")
    ap.add_argument("--print-input", action="store_true", help="print the LAMMPS input and exit")
    ap.add_argument("--sweep", action="store_true",
                    help="measure the baseline table (both styles, 1e4/1e5/1e6 bonds, 1 and 2 ranks)")
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)

    if args.print_input:
        n, _, _ = choose_size(args.bonds, args.lattice)
        print(make_input(n, args.lattice, args.style, args.steps,
                         args.warmup or max(10, args.steps // 10), args.ranks), end="")
        return 0
    try:
        if args.sweep:
            rows = sweep(args.repeats, ["rotational", "spring"],
                         [10_000, 100_000, 1_000_000], [1, 2], args.lattice)
            print(f"machine: {_machine()}; LAMMPS {rows[0]['lammps_version']}")
            print("| law | lattice | bonds | particles | ranks | steps | best bond-steps/s "
                  "| worst | spread | Bond % of loop |")
            print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            for r in rows:
                print(f"| {r['law']} | {r['lattice']} | {r['bonds']} | {r['particles']} | "
                      f"{r['ranks']} | {r['steps']} | {r['best']:.3e} | {r['worst']:.3e} | "
                      f"{r['spread_pct']:.1f}% | {r['bond_pct']:.0f} |")
            if args.json:
                print(json.dumps(rows, indent=1))
            return 0
        res = run_lammps_block(args.bonds, args.steps, args.ranks, args.lattice,
                               args.style, warmup=args.warmup, keep_dir=args.keep)
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res))
    else:
        print(f"{res['law']} {res['lattice']}: {res['bonds']} bonds, {res['particles']} particles, "
              f"{res['ranks']} rank(s), {res['steps']} steps in {res['wall_s']:.4g} s -> "
              f"{res['bond_steps_per_s']:.4g} bond-steps/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
