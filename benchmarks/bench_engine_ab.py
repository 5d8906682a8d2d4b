"""Paired A/B of the bond engine against another checkout, robust on a shared machine.

Each measurement runs this tree's code and the peer's (e.g. a worktree of the commit before a
change) at the same time, one process pinned to each CPU core (``taskset``), each on one
Taichi thread, and swaps the cores every round: a background load then falls on both alike.
Paths: ``serial`` (all steps in one launch, bonds one by one) and ``pool`` (gather mode on the
thread pool, bonds in unrolled batches of 8 or SIMD lanes) — the code of the bond loop and the
particle updates that every path shares. Prints per row the best ns per bond-step of each and
the throughput ratio this / peer (the median over rounds, and each round).

    python benchmarks/bench_engine_ab.py --peer-tree ../old --sizes 1e4,1e5 --rounds 3
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def worker(args) -> dict:
    sys.path.insert(0, os.path.join(os.getcwd(), "benchmarks"))
    from tibpm.runtime import init_taichi

    init_taichi("cpu", "f64", cpu_threads=1)
    import taichi as ti

    import bench_bonds as bb
    try:
        from tibpm.engine import Simulation
        no_spin = {"spin": False}
    except ImportError:  # a checkout from before tibpm.engine
        from tibpm.engine import Simulation
        no_spin = {"lanes": False}
    system, v0 = bb.block_system(int(float(args.bonds)), "cubic")
    law = bb.make_law(args.law)
    kw = (dict(serial_below=10 ** 9) if args.path == "serial" else
          dict(serial_below=0, accumulate="gather", **no_spin))
    sim = Simulation(system, law, bb.lb.DT, alpha=bb.lb.SHEAR_MODULUS / bb.lb.YOUNG,
                     tangential=True, moments=True, **kw)
    sim.v.from_numpy(v0)
    for _ in range(3):
        sim.step(3)
    ti.sync()
    t0 = time.perf_counter()
    sim.step(5)
    ti.sync()
    steps = max(5, int(args.sample_s / max((time.perf_counter() - t0) / 5, 1e-7)))
    best = float("inf")
    for _ in range(args.samples):
        t0 = time.perf_counter()
        sim.step(steps)
        ti.sync()
        best = min(best, (time.perf_counter() - t0) / steps)
    return {"bonds": system.n_bonds, "ns_per_bond_step": best / system.n_bonds * 1e9}


def paired(tree_a, tree_b, cores, args, size, law, path):
    procs = []
    for tree, core in zip((tree_a, tree_b), cores):
        cmd = ["taskset", "-c", str(core), sys.executable, os.path.join(HERE, "bench_engine_ab.py"),
               "--worker", "--bonds", str(size), "--law", law, "--path", path,
               "--samples", str(args.samples), "--sample-s", str(args.sample_s)]
        procs.append(subprocess.Popen(cmd, cwd=tree, env=dict(os.environ, PYTHONPATH=tree),
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                      text=True))
    out = []
    for p in procs:
        text, _ = p.communicate()
        lines = [ln for ln in text.splitlines() if ln.startswith("{")]
        if p.returncode or not lines:
            raise RuntimeError(f"worker failed ({size}, {law}, {path})")
        out.append(json.loads(lines[-1]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--peer-tree", required=False)
    ap.add_argument("--sizes", default="1e4,1e5")
    ap.add_argument("--laws", default="elastic,maxwell")
    ap.add_argument("--paths", default="serial,pool")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--samples", type=int, default=5)
    ap.add_argument("--sample-s", type=float, default=0.3)
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--bonds", default="1e4", help=argparse.SUPPRESS)
    ap.add_argument("--law", default="elastic", help=argparse.SUPPRESS)
    ap.add_argument("--path", default="serial", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args)))
        return 0
    if not args.peer_tree:
        ap.error("--peer-tree DIR is required")
    peer = os.path.abspath(args.peer_tree)
    print(f"# this tree {ROOT}, peer {peer}, load average {os.getloadavg()}")
    print("| path | law | bonds | this [ns/bond-step] | peer [ns/bond-step] | this/peer "
          "throughput (median) | per round |\n|---|---|---|---|---|---|---|")
    for size in args.sizes.split(","):
        for law in args.laws.split(","):
            for path in args.paths.split(","):
                ratios, ours, theirs = [], [], []
                for rnd in range(args.rounds):
                    cores = (0, 1) if rnd % 2 == 0 else (1, 0)
                    a, b = paired(ROOT, peer, cores, args, size, law, path)
                    ours.append(a["ns_per_bond_step"])
                    theirs.append(b["ns_per_bond_step"])
                    ratios.append(b["ns_per_bond_step"] / a["ns_per_bond_step"])
                print(f"| {path} | {law} | {a['bonds']} | {min(ours):.1f} | {min(theirs):.1f} | "
                      f"{statistics.median(ratios):.3f} | "
                      + ", ".join(f"{r:.3f}" for r in ratios) + " |", flush=True)
    print(f"# load average at the end {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
