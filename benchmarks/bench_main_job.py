#!/usr/bin/env python3
"""Wall time of the main job, ``tibpm scene run oscillatory_shear`` as typed, and where it goes.

Runs the command ``--runs`` times in fresh processes (the ``tibpm`` console script, Taichi's
offline cache warm after a first run that is not counted) and prints each wall time and the
median; with ``--peer-tree DIR`` the same command of another checkout of tibpm (its package
on PYTHONPATH) runs interleaved with this one's, and the ratio of the medians is printed. With
``--phases`` one more run of each tree in-process with timers on the functions of each phase
(exclusive times: a phase's own time, less the phases it calls), s:

- imports: numpy, Taichi, tibpm (the CLI and the scene runners);
- scene load and checks: the scene file, the network check, the step budget (the slab's
  stable-step estimate), the static β;
- Taichi start (``ti.init``);
- rheometer build: the Simulation's fields and kernels (Taichi's AST pass and cache load at
  their first launch), the static slab response;
- elastic β run (``run.beta_method = "elastic"`` only);
- per frequency: the steps (the step kernel's launches), the stability checks and samples
  (host round trips), the setup (masses, Δt, motion, reset), the fit;
- record: the Dataset (xarray; its first use imports dask), the netCDF write, the printed
  table (the record read back).

The load average is printed before and after: the machine these numbers come from is shared.

Usage::

    python benchmarks/bench_main_job.py --runs 5 --phases
    python benchmarks/bench_main_job.py --runs 5 --phases --peer-tree /path/to/other/checkout
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
COMMAND = ["scene", "run", "oscillatory_shear", "--quiet"]

# label -> (module, attribute path) of the functions timed in --phases; absent ones are skipped
TIMED = [
    ("scene load and checks", "tibpm.scenes.loader", "load_scene"),
    ("Taichi start", "tibpm.runtime", "init_taichi"),
    ("rheometer build", "tibpm.scenes.rheometer_slab", "Rheometer.__init__"),
    ("elastic β run", "tibpm.scenes.oscillatory_shear", "measure_beta"),
    ("frequency: steps", "tibpm.engine.simulation", "Simulation._launch"),
    ("frequency: checks and samples", "tibpm.engine.diagnostics", "check_stability"),
    ("frequency: checks and samples", "tibpm.engine.diagnostics", "Diagnostics.probe"),
    ("frequency: checks and samples", "tibpm.engine.simulation", "Simulation.group_forces"),
    ("frequency: setup", "tibpm.engine.simulation", "Simulation.set_masses"),
    ("frequency: setup", "tibpm.engine.simulation", "Simulation.set_dt"),
    ("frequency: setup", "tibpm.engine.simulation", "Simulation.set_motion"),
    ("frequency: setup", "tibpm.engine.simulation", "Simulation.reset"),
    ("frequency: fit", "tibpm.scenes.oscillatory_shear", "fit"),
    ("frequency: fit", "tibpm.scenes.oscillatory_shear", "harmonic_ratios"),
    ("frequency: rest", "tibpm.scenes.oscillatory_shear", "measure_frequency"),
    ("record: Dataset", "tibpm.io.record", "RecordBuilder.dataset"),
    ("record: inertia predictions", "tibpm.scenes.oscillatory_shear", "inertia_predictions"),
    ("record: netCDF write", "tibpm.io.record", "KeptRecord.__exit__"),
    ("record: printed table", "tibpm.analysis.record_summary", "moduli_table"),
]


#: phases timed as a whole (what they call is not split out)
INCLUSIVE = {"elastic β run"}


def load() -> str:
    return "%.2f %.2f %.2f" % os.getloadavg()


def tree_env(tree: str | None) -> dict:
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.path.abspath(tree)
    else:
        env["PYTHONPATH"] = ROOT
    return env


def command(out: str) -> list[str]:
    exe = shutil.which("tibpm", path=os.path.dirname(sys.executable)) or shutil.which("tibpm")
    if exe is None:
        return [sys.executable, "-c", "import sys; from tibpm.cli.main import main; "
                "sys.exit(main(sys.argv[1:]))", *COMMAND, "--out", out]
    return [exe, *COMMAND, "--out", out]


def one_run(tree: str | None) -> dict:
    """Wall time (s) of one fresh-process run, its CPU time (user + system, s: on a shared
    machine nearer to what a quiet one would take) and the record's own wall time (s)."""
    with tempfile.TemporaryDirectory() as out:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(command(out), env=tree_env(tree), capture_output=True, text=True,
                              cwd=ROOT)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if proc.returncode != 0:
            raise RuntimeError(f"{tree or ROOT}: exit {proc.returncode}\n{proc.stderr[-2000:]}")
        line = next(ln for ln in proc.stdout.splitlines() if "wall time" in ln)
        scene_wall = float(line.split("wall time")[1].split()[0])
        beta = line.split("β =")[1].split(";")[0].strip()
    return {"wall_s": wall, "cpu_s": cpu, "record_wall_s": scene_wall, "beta": beta}


def phases_run(tree: str | None) -> dict:
    """One in-process run of ``tree`` (this checkout when None) with the phase timers."""
    proc = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker"],
                          env=tree_env(tree), capture_output=True, text=True, cwd=ROOT)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"phases worker failed:\n{(proc.stdout + proc.stderr)[-3000:]}")
    return json.loads(lines[-1])


def worker() -> None:
    """The --phases run, in this process: time the imports, patch the timers, run the job."""
    import importlib

    start = time.perf_counter()
    own: dict[str, float] = {}
    cpu: dict[str, float] = {}
    stack: list[list] = []

    def add(label, seconds, cpu_seconds=0.0):
        own[label] = own.get(label, 0.0) + seconds
        cpu[label] = cpu.get(label, 0.0) + cpu_seconds

    for label, mod in (("imports: numpy", "numpy"), ("imports: Taichi", "taichi"),
                       ("imports: tibpm CLI and scenes", "tibpm.scenes")):
        t, c = time.perf_counter(), time.process_time()
        importlib.import_module(mod)
        add(label, time.perf_counter() - t, time.process_time() - c)
    cli = importlib.import_module("tibpm.cli.main")

    def timed(label, fn):
        def wrapper(*a, **k):
            if stack and stack[-1][0] in INCLUSIVE:   # inside a phase timed as a whole
                return fn(*a, **k)
            stack.append([label, time.perf_counter(), 0.0, time.process_time(), 0.0])
            try:
                return fn(*a, **k)
            finally:
                lab, t0, inner, c0, inner_cpu = stack.pop()
                total, total_cpu = time.perf_counter() - t0, time.process_time() - c0
                add(lab, total - inner, total_cpu - inner_cpu)
                if stack:
                    stack[-1][2] += total
                    stack[-1][4] += total_cpu
        return wrapper

    for label, modname, attr in TIMED:
        try:
            mod = importlib.import_module(modname)
        except ImportError:
            continue
        owner, name = mod, attr
        if "." in attr:
            cls, name = attr.split(".")
            owner = getattr(mod, cls, None)
        if owner is None or not hasattr(owner, name):
            continue
        original = getattr(owner, name)
        wrapped = timed(label, original)
        setattr(owner, name, wrapped)
        if owner is mod:   # modules that imported the function by name hold their own reference
            for other in list(sys.modules.values()):
                if (getattr(other, "__name__", "").startswith("tibpm.")
                        and getattr(other, name, None) is original):
                    setattr(other, name, wrapped)
    with tempfile.TemporaryDirectory() as out:
        t, c = time.perf_counter(), time.process_time()
        rc = cli.main([*COMMAND, "--out", out])
        job, job_cpu = time.perf_counter() - t, time.process_time() - c
    own["main: the rest"] = job - sum(v for k, v in own.items() if not k.startswith("imports"))
    cpu["main: the rest"] = job_cpu - sum(v for k, v in cpu.items() if not k.startswith("imports"))
    print(json.dumps({"rc": rc, "in_process_s": time.perf_counter() - start,
                      "in_process_cpu_s": time.process_time(), "own": own, "cpu": cpu}))


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="timed fresh-process runs per tree")
    ap.add_argument("--peer-tree", metavar="DIR", help="another checkout, run interleaved")
    ap.add_argument("--phases", action="store_true", help="also one timed in-process run each")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker()
        return 0
    trees = [("this", None)] + ([("peer", args.peer_tree)] if args.peer_tree else [])
    print(f"load average before: {load()}")
    for name, tree in trees:   # warm Taichi's offline cache, not counted
        if args.runs:
            one_run(tree)
    runs = {name: [] for name, _ in trees}
    for _ in range(args.runs):
        for name, tree in trees:
            runs[name].append(one_run(tree))
    print(f"load average after the timed runs: {load()}")
    for name, tree in trees if args.runs else ():
        walls = [r["wall_s"] for r in runs[name]]
        cpus = [r["cpu_s"] for r in runs[name]]
        rec = [r["record_wall_s"] for r in runs[name]]
        print(f"{name} ({tree or ROOT}): β = {runs[name][0]['beta']}; wall [s] "
              + " ".join(f"{w:.2f}" for w in walls)
              + f"; median {median(walls):.2f} (record's wall time median {median(rec):.2f}); "
              f"CPU [s] " + " ".join(f"{c:.2f}" for c in cpus) + f"; median {median(cpus):.2f}")
    if args.peer_tree and args.runs:
        for what in ("wall_s", "cpu_s"):
            ratio = (median([r[what] for r in runs["peer"]])
                     / median([r[what] for r in runs["this"]]))
            print(f"peer / this, medians of {what[:-2]} time: {ratio:.2f}")
    if args.phases:
        found = {name: phases_run(tree) for name, tree in trees}
        labels = list(dict.fromkeys([k for f in found.values() for k in f["own"]]))
        print("\n| phase | " + " | ".join(f"{n}: wall [s] | {n}: CPU [s]" for n, _ in trees)
              + " |")
        print("|---|" + "---:|---:|" * len(trees))
        for label in labels:
            print(f"| {label} | " + " | ".join(
                f"{found[n]['own'].get(label, 0.0):.2f} | {found[n]['cpu'].get(label, 0.0):.2f}"
                for n, _ in trees) + " |")
        print("| in-process total | " + " | ".join(
            f"{found[n]['in_process_s']:.2f} | {found[n]['in_process_cpu_s']:.2f}"
            for n, _ in trees) + " |")
        print(f"load average after the phase runs: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
