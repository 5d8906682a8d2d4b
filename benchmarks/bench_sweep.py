"""Distributed sweep against the scene's own sequential sweep.

The default rheometer scene (``oscillatory_shear``: 4×4×6 cubic slab, material 1) over 8
frequencies, run (1) by the scene itself, sequentially, in a child process, and (2) by ``tibpm
sweep`` on a LocalCluster of 2 worker processes: per frequency a measurement task (its mass
scaling takes the static β, so it starts at once) and a record task, and β measured once, by a
task of its own beside them. Prints both wall times (the sweep with and without the cluster's
start), the speed-up, the largest relative difference of the moduli and β, the CPU seconds each
spent (the client's and the workers' processes), how long each worker computed, and
``os.getloadavg()`` beside each timing (the machine is shared: on a busy machine the extra CPU
work of the distributed run, not its parallelism, decides). The sequential run goes first and
last; the speed-up is taken against their mean.

Both sides do the same before their clocks: the worker preload (``tibpm.study.worker``:
tibpm's engine, scenes and analysis and xarray imported, one netCDF file written and read),
which the sweep's forked workers inherit from this process; Taichi's start is inside both clocks
(the sequential process's own, each worker's in the sweep). ``--commands`` times both commands
from a fresh process (everything inside the clock); ``--timeline`` prints every task of the last
sweep (worker, start, duration). Each side runs once untimed first (``--no-warmup`` leaves that
out): its kernels are then in Taichi's offline cache, as on every run after the first on a
machine (a worker compiles them all, about 1.3 s, where they are not).

``--seeds N``: the ensemble instead of the frequencies: ``tibpm sweep --seeds N`` of the
scene (its own frequencies; one task per seed, its β run a task beside it) against the same N
runs (``packing.seed`` = 0 … N − 1) one after another in the child process, each seed's
moduli and β compared (the cubic default lattice ignores the seed: the N runs are then the
same run; ``--set packing.kind="random"`` … makes them N packings).

    python benchmarks/bench_sweep.py [--workers 2] [--repeat 1] [--commands] [--timeline]
                                     [--no-warmup] [--set K=V] [--seeds N]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np

OMEGAS = [float(w) for w in np.geomspace(0.6, 632.0, 8)]   # rad/s


def sequential(out, sets=(), seeds=None) -> tuple[float, float, object]:
    """(wall, CPU seconds, record) of the scene's own sweep, in a fresh process of its own
    (this process never starts Taichi, so a LocalCluster here may fork its workers:
    ``worker_start_method``); with ``seeds``, its record is a list: seed 0 … seeds − 1."""
    import json
    import subprocess
    import sys

    import xarray as xr

    argv = [sys.executable, __file__, "--sequential-child", out]
    argv += [x for kv in sets for x in ("--set", kv)]
    argv += ["--seeds", str(seeds)] if seeds else []
    done = subprocess.run(argv, check=True, capture_output=True, text=True)
    res = json.loads(done.stdout.strip().splitlines()[-1])
    records = [xr.open_dataset(p).load() for p in res["paths"]]
    return res["wall"], res["cpu"], records if seeds else records[0]


def scene_runs(sets=(), seeds=None) -> list:
    """(out subfolder, overrides) of each sequential run: the frequencies in one run, or one
    run per seed 0 … seeds − 1 at the scene's own frequencies."""
    if not seeds:
        return [("", list(sets) + [("run.omega", OMEGAS)])]
    return [(f"seed{s}", list(sets) + [("packing.seed", s)]) for s in range(seeds)]


def sequential_child(out, sets=(), seeds=None):
    """The sequential run itself: print its wall and CPU seconds and record path as JSON.

    Before its clock it does what this benchmark's own process does before the sweep's clock
    (the worker preload: tibpm's engine, scenes and analysis, xarray, one netCDF file written
    and read); Taichi's start is inside it, as the sweep's workers start Taichi inside
    theirs."""
    import json

    from tibpm.runtime import init_taichi
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear as osc
    from tibpm.study.worker import dask_setup

    dask_setup()
    runs = [(os.path.join(out, sub), load_scene("oscillatory_shear", kv))
            for sub, kv in scene_runs(sets, seeds)]
    t0, c0 = time.perf_counter(), time.process_time()
    init_taichi(arch="cpu")
    paths = [str(osc.run(scene, where, progress=False, echo=None)) for where, scene in runs]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    print(json.dumps({"wall": wall, "cpu": cpu, "paths": paths}))


def _cpu_seconds() -> float:
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def _busy(stream) -> list[float]:
    """Seconds each worker spent computing tasks (dask's task stream), longest first."""
    busy: dict = {}
    for rec in stream:
        for ss in rec["startstops"]:
            if ss["action"] == "compute":
                busy[rec["worker"]] = busy.get(rec["worker"], 0.0) + ss["stop"] - ss["start"]
    return sorted(busy.values(), reverse=True)


def distributed(out, workers: int, sets=(), start=None, seeds=None) -> tuple[
        float, float, float, list, object]:
    """(wall time with the cluster's start and close, wall time of the sweep alone, CPU
    seconds of the client and the workers, dask's task stream (:func:`_busy`,
    :func:`timeline`), record); with ``seeds``, the sweep of that many seeds at the scene's
    own frequencies."""
    import xarray as xr
    from distributed import get_task_stream

    from tibpm.study.cluster import connect
    from tibpm.study.scene_sweep import run_sweep

    t0, c0 = time.perf_counter(), time.process_time()
    with connect(None, workers, start_method=start) as client:
        t1 = time.perf_counter()
        with get_task_stream(client) as stream:
            overs = [] if seeds else [("run.omega", OMEGAS)]
            res = run_sweep(client, "oscillatory_shear", overs, sets, out=out,
                            progress=False, timeout=300, seeds=seeds)
        sweep = time.perf_counter() - t1
        cpu = time.process_time() - c0 + sum(client.run(_cpu_seconds).values())
    total = time.perf_counter() - t0
    if res.path is None:
        raise SystemExit(f"sweep failed: {res.outcome.failed}")
    return total, sweep, cpu, stream.data, xr.open_dataset(res.path).load()


def timeline(stream) -> list[str]:
    """One line per task computed: worker (last digits of its address), start (s after the
    first task began), duration (s) and task."""
    runs = [(ss["start"], ss["stop"], rec["worker"], str(rec["key"])) for rec in stream
            for ss in rec["startstops"] if ss["action"] == "compute"]
    first = min(r[0] for r in runs)
    workers = sorted({r[2] for r in runs})
    return [f"  worker {workers.index(w)}  {a - first:6.2f} s  {b - a:5.2f} s  "
            f"{key.removeprefix('tibpm-').rsplit('-', 2)[0]}"
            for a, b, w, key in sorted(runs)]


def commands(tmp, workers: int, sets=()) -> list:
    """Wall times of the two commands a user types, each a fresh process."""
    import shutil
    import subprocess
    import sys

    # the command of this Python's environment (also when it is not activated)
    tibpm = shutil.which("tibpm", path=os.path.dirname(sys.executable)) or "tibpm"
    omega = ",".join(repr(w) for w in OMEGAS)
    rows, extra = [], [x for kv in sets for x in ("--set", kv)]
    for name, argv in (
            ("command: tibpm scene run", [tibpm, "scene", "run", "oscillatory_shear", "--set",
                                          f"run.omega=[{omega}]", "--out", f"{tmp}/cli_seq",
                                          "--quiet"]),
            (f"command: tibpm sweep --workers {workers}",
             [tibpm, "sweep", "oscillatory_shear", "--over", f"run.omega={omega}",
              "--workers", str(workers), "--out", f"{tmp}/cli_dask", "--quiet"])):
        load = os.getloadavg()
        t0 = time.perf_counter()
        subprocess.run(argv + extra, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rows.append((name, time.perf_counter() - t0, None, load))
    return rows


def rel_diff(a, b) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


def record_differences(ds, ref) -> tuple[float, float, float]:
    """The largest relative differences (β, G′, G″) of the sweep's record ``ds`` to the
    sequential record ``ref``, or to each seed's in a list ``ref`` (seed k: ``ds``'s
    ``packing_seed`` = k)."""
    from tibpm.analysis.ensembles import SEED_DIM

    pairs = ([(ds, ref)] if not isinstance(ref, list) else
             [(ds.sel({SEED_DIM: k}), r) for k, r in enumerate(ref)])
    out = np.zeros(3)
    for a, b in pairs:
        out = np.maximum(out, [abs(float(a.micro_macro_factor) / float(b.micro_macro_factor)
                                   - 1),
                               rel_diff(a.storage_modulus.values, b.storage_modulus.values),
                               rel_diff(a.loss_modulus.values, b.loss_modulus.values)])
    return tuple(float(v) for v in out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="distributed runs (fresh clusters)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="change the scene for both runs (e.g. 'packing.cells=[6,6,10]')")
    ap.add_argument("--commands", action="store_true",
                    help="also time `tibpm scene run` and `tibpm sweep` as fresh processes")
    ap.add_argument("--no-warmup", action="store_true",
                    help="leave out the untimed first run of each side (which fills Taichi's "
                         "offline cache with its kernels where they are not yet there)")
    ap.add_argument("--timeline", action="store_true",
                    help="print every task of the last sweep: worker, start, duration")
    ap.add_argument("--start", action="append", choices=("auto", "spawn", "fork"),
                    help="how the LocalCluster starts its workers (repeatable: each is run "
                         "--repeat times; default: auto, tibpm's own choice)")
    ap.add_argument("--seeds", type=int, metavar="N",
                    help="sweep N seeds (tibpm sweep --seeds N, the scene's own frequencies) "
                         "against the same N runs one after another, instead of 8 frequencies")
    ap.add_argument("--sequential-child", metavar="OUT", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.seeds is not None and args.seeds < 2:
        ap.error(f"--seeds {args.seeds}: expected at least 2 (an interval needs two seeds)")
    if args.sequential_child:
        return sequential_child(args.sequential_child, args.set, args.seeds)
    starts = args.start or ["auto"]
    from tibpm.study.worker import dask_setup

    dask_setup()   # this process's imports, as the sequential child's precede its clock
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        if not args.no_warmup:
            # Taichi's offline cache holds the kernels of each side's configuration (the
            # workers run one CPU thread, the scene its default) once that side has run here
            load = os.getloadavg()
            wall, cpu, _ = sequential(os.path.join(tmp, "warm_seq"), args.set, args.seeds)
            rows.append(("warm-up, not in the ratios: sequential", wall, cpu, load))
            load = os.getloadavg()
            wall, _, cpu, _, _ = distributed(os.path.join(tmp, "warm_dask"), args.workers,
                                             args.set, None if starts[0] == "auto" else starts[0],
                                             args.seeds)
            rows.append(("warm-up, not in the ratios: tibpm sweep", wall, cpu, load))
        load0 = os.getloadavg()
        seq1, cpu1, ref = sequential(os.path.join(tmp, "seq1"), args.set, args.seeds)
        rows.append(("sequential (scene, 1 process)", seq1, cpu1, load0))
        dist = []
        for n, start in enumerate(s for s in starts for _ in range(args.repeat)):
            from tibpm.study.cluster import worker_start_method

            how = worker_start_method() if start == "auto" else start
            load = os.getloadavg()
            total, sweep, cpu, stream, ds = distributed(os.path.join(tmp, f"dask{n}"),
                                                        args.workers, args.set,
                                                        None if start == "auto" else start,
                                                        args.seeds)
            dist.append((total, sweep, ds, _busy(stream)))
            rows.append((f"tibpm sweep, {args.workers} workers ({how}), with cluster start",
                         total, cpu, load))
            rows.append((f"tibpm sweep, {args.workers} workers ({how}), sweep alone", sweep,
                         None, load))
        load = os.getloadavg()
        seq2, cpu2, _ = sequential(os.path.join(tmp, "seq2"), args.set, args.seeds)
        rows.append(("sequential again", seq2, cpu2, load))
        if args.commands and not args.seeds:
            rows += commands(tmp, args.workers, args.set)
    seq = 0.5 * (seq1 + seq2)
    scene = "the default rheometer scene" + (f" with {' '.join(args.set)}" if args.set else "")
    what = (f"{args.seeds} seeds (packing.seed 0–{args.seeds - 1}) at the scene's frequencies"
            if args.seeds else
            f"{len(OMEGAS)} frequencies {OMEGAS[0]:g}–{OMEGAS[-1]:g} rad/s")
    print(f"{scene}, {what}, {os.cpu_count()} CPU cores")
    print("| run | wall time [s] | CPU time [s] | load average before (1, 5, 15 min) |")
    print("|---|---|---|---|")
    for name, wall, cpu, load in rows:
        cpu = "" if cpu is None else f"{cpu:.1f}"
        print(f"| {name} | {wall:.2f} | {cpu} | {load[0]:.2f}, {load[1]:.2f}, {load[2]:.2f} |")
    ratios = [seq / d[0] for d in dist]
    print(f"each run's speed-up with the cluster's start: {', '.join(f'{r:.2f}x' for r in ratios)}"
          f" (median {float(np.median(ratios)):.2f}x, worst {min(ratios):.2f}x)")
    best_total = min(d[0] for d in dist)
    best_sweep = min(d[1] for d in dist)
    beta_wall = float((ref[0] if isinstance(ref, list) else ref).attrs["beta_wall_time_s"])
    print(f"best speed-up over the mean sequential {seq:.2f} s: {seq / best_total:.2f}x with the "
          f"cluster's start, {seq / best_sweep:.2f}x for the sweep alone")
    print(f"β run: {beta_wall:.2f} s of the first sequential run (in the sweep a task beside "
          "the frequencies, which need no β to start)")
    for total, sweep, _, busy in dist:
        print(f"workers computing: {', '.join(f'{b:.2f}' for b in busy)} s of the sweep's "
              f"{sweep:.2f} s")
    if args.timeline:
        print("tasks of the last sweep:")
        print("\n".join(timeline(stream)))
    worst = 0.0
    for _, _, ds, _ in dist:
        d_beta, d_gp, d_gpp = record_differences(ds, ref)
        worst = max(worst, d_beta, d_gp, d_gpp)
        ok = max(d_beta, d_gp, d_gpp) <= 1e-10
        print(f"largest relative difference to the sequential {'runs' if args.seeds else 'sweep'}"
              f": β {d_beta:.2e}, G′ {d_gp:.2e}, G″ {d_gpp:.2e} "
              f"({'within' if ok else 'NOT within'} 1e-10)")
    return {"speedups": ratios, "worst_difference": worst}


if __name__ == "__main__":
    main()
