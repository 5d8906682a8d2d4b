#!/usr/bin/env python3
"""The cost of a checkpoint: its size and its write and read times at 1e4 to 1e6 bonds.

The bonded block of ``benchmarks/bench_bonds.py`` (simple cubic lattice, touching spheres of
radius 0.5 mm) with the 4-arm Maxwell law of material 1, all four bond components (normal,
tangential, bending, twisting), after two steps. Measured, best of ``--repeat``:

* size: bytes of ``Simulation.save`` (npz, uncompressed), per bond and per particle;
* write: ``Simulation.save`` (every field's ``to_numpy``, the zip, fsync, rename), s;
* read: ``Simulation.restore`` into the same simulation (read, CRC checks, ``from_numpy``), s;
* share of a run checkpointed every 10 minutes: write / 600 s.

Usage::

    python benchmarks/bench_checkpoint.py                       # table, 1e4 1e5 1e6 bonds
    python benchmarks/bench_checkpoint.py --sizes 1e4,1e5 --out results/checkpoint.md
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from benchmarks.bench_bonds import block_system, make_law  # noqa: E402  (the shared block)

INTERVAL_S = 600.0   # a checkpoint every 10 minutes


def measure(bonds_target: int, repeat: int, folder: str) -> dict:
    """One block of about ``bonds_target`` bonds: its checkpoint's size (bytes) and the best
    write and read times (s)."""
    import taichi as ti

    from benchmarks import lammps_bpm as lb
    from tibpm.engine import Simulation
    from tibpm.runtime import restart_taichi

    restart_taichi()
    system, v0 = block_system(bonds_target, "cubic")
    sim = Simulation(system, make_law("maxwell"), lb.DT, alpha=lb.SHEAR_MODULUS / lb.YOUNG,
                     tangential=True, moments=True)
    sim.v.from_numpy(v0)
    sim.step(2)
    ti.sync()
    path = os.path.join(folder, f"block_{bonds_target}.checkpoint.npz")
    write, read = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        sim.save(path)
        write.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sim.restore(path)
        ti.sync()
        read.append(time.perf_counter() - t0)
    size = os.path.getsize(path)
    os.remove(path)
    return {"bonds": system.n_bonds, "particles": system.n_particles, "bytes": size,
            "per_bond": size / system.n_bonds, "per_particle": size / system.n_particles,
            "write_s": min(write), "read_s": min(read),
            "share": min(write) / INTERVAL_S}


def table(rows) -> str:
    lines = ["| bonds | particles | size (MB) | bytes per bond | bytes per particle | write (s) "
             "| read (s) | write / 10 min |",
             "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['bonds']:,} | {r['particles']:,} | {r['bytes'] / 1e6:.2f} | "
                     f"{r['per_bond']:.0f} | {r['per_particle']:.0f} | {r['write_s']:.3f} | "
                     f"{r['read_s']:.3f} | {r['share'] * 100:.3f} % |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="1e4,1e5,1e6", help="bond counts, comma separated")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--out", help="write the results page (markdown) here")
    args = p.parse_args(argv)
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    with tempfile.TemporaryDirectory() as folder:
        rows = [measure(int(float(s)), args.repeat, folder) for s in args.sizes.split(",")]
    text = table(rows)
    print(text)
    if args.out:
        import subprocess

        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=os.path.dirname(HERE),
                                capture_output=True, text=True).stdout.strip() or "unknown"
        load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
        with open(args.out, "w") as fh:
            fh.write(PAGE.format(table=text, sizes=args.sizes, commit=commit, load=load))
    return 0


PAGE = """# The cost of a checkpoint

`Simulation.save` (the checkpoint a scene run writes with `--checkpoint-every`, plus its few
rows) of a bonded block (simple cubic lattice, the 4-arm Maxwell law, all four bond
components) after two steps: the file's size, and the best of three write and read
(`Simulation.restore`) times on the CPU, in f64.

{table}

Bytes per bond and per particle are the file's size over the bonds and over the
particles (each of the two includes the other's state). The
size is nearly all bond state: per bond the history (extension, the law's arm histories,
the vector histories in the co-rotating frame and the frame itself), the reference geometry and
the broken flag; per particle the position, velocity, spin, orientation, mass and inertia. It
is written uncompressed (no compression to wait for) and fsync'ed before the rename. The last
column is the write time over a 10-minute interval: the share of the run that a checkpoint
every 10 minutes costs. Measured at commit {commit}, load average {load} (1, 5, 15 min) on 2
shared cores.

## Which paths resume bit for bit, and why

A checkpoint holds every field exactly (f64, uncompressed), so a resume loses nothing; whether
the resumed run then equals the uninterrupted one bit for bit depends only on whether the step
path sums each particle's forces in a fixed order, which a resume does not change (the scene
runs' batches also start their step launches at the same steps: `SceneCheckpoints.run_batches`).

| path (`tibpm/engine/step_paths/choice.py`) | taken | order of the force sums | resumed run |
|---|---|---|---|
| serial | CPU, under `serial_below` (4000) bonds: the physics tests and the small scenes | one thread, bonds in index order | bit-identical: `tests/engine/test_checkpoint.py` (field for field), `tests/scenes/test_scene_checkpoints.py` and `tests/study/test_study.py` (records `assert_identical`, SIGKILL included; the sweep's workers on one thread) |
| domains, gather (pool or spin threads) | CPU, larger samples with no pair-loop term | fixed: a thread owns its domain's particles (halo particles after a barrier), or each particle sums its bonds' buffers in CSR order | bit-identical, field for field: `tests/engine/test_checkpoint.py::test_resume_on_the_threaded_paths` (TIBPM_SLOW: a 1022-bond random packing, Burgers law, all four components, 2 threads, 100 steps, the checkpoint, 100 more) |
| atomic adds on threads | a pair-loop term (contacts, walls, volumetric terms) or a deforming cell above `serial_below` bonds (below it they run on the serial path), every GPU | the order the threads reach a particle: not fixed, so two uninterrupted runs can differ too | equal to rounding: the same test asks 1e-12 of each field's largest value (the paths agree so: `tests/engine/test_step_paths.py`); measured on 2 CPU threads at 1022 bonds: bit-identical (concurrent adds to one particle are rare); on a GPU not measured |

Regenerate:

```sh
python benchmarks/bench_checkpoint.py --sizes {sizes} --out results/checkpoint.md
```
"""

if __name__ == "__main__":
    sys.exit(main())
