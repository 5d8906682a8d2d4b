"""Regenerate results/process_outlet.md and results/process_outlet.png: the gravity flow out of
a container (scenes/gravity_flow_outlet.toml), the source's μ′_sim = τ_walls/ε̇ with ε̇ =
|H₀ − H₁|/(H₀(t₁ − t₀)) beside μ′(2πε̇) and η₀, with the bond-based volumetric term (the
scene's default) and without it, and with frictionless walls. benchmarks/process_report.py
appends the fragment to results/process.md.

    PYTHONPATH=. python benchmarks/gravity_outlet_report.py [--out DIR]   (repository root)

Runs on Taichi's CPU arch, f64, in one process; prints the load average with the timings.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
SCENE = str(ROOT / "scenes" / "gravity_flow_outlet.toml")
#: (label, overrides, keep the [volumetric] term)
VARIANTS = (("bond-based term ν = 0.45, friction 0.1 (default)", [], True),
            ("no volumetric term, friction 0.1", [], False),
            ("bond-based term, frictionless walls", ["run.wall_friction=0.0"], True),
            ("bond-based term, friction 0.3", ["run.wall_friction=0.3"], True),
            ("bond-based term, friction 0.1, no particle contacts",
             ["run.particle_contacts=false"], True))


def run_variant(overrides, keep_term, out, page_only=False):
    """(record, wall time s) of the outlet scene with ``overrides``; without ``keep_term`` its
    [volumetric] section is dropped (``page_only``: read the record in ``out`` back)."""
    from tibpm.scene import load_scene
    from tibpm.scenes import RUNNERS

    if page_only:
        ds = xr.open_dataset(Path(out) / "gravity_flow_outlet.nc")
        return ds, float(ds.attrs["wall_time_s"])

    scene = load_scene(SCENE, overrides + ["run.vtk=false"])
    if not keep_term:
        scene = dataclasses.replace(scene, sections={k: v for k, v in scene.sections.items()
                                                     if k != "volumetric"})
    t0 = time.perf_counter()
    ds = xr.open_dataset(RUNNERS[scene.runner].run(scene, out, progress=False))
    return ds, time.perf_counter() - t0


def f(x, digits=4):
    return f"{float(x):.{digits}g}"


def window(ds, fractions=(0.25, 0.75)):
    """(T,) bool of the samples in the scene's ε̇ window."""
    t = ds.time.values
    return (t >= fractions[0] * t[-1] - 1e-12) & (t <= fractions[1] * t[-1] + 1e-12)


def force_balance_shear(ds, g=9.81):
    """Mean over the window of (weight inside − bottom force)/(perimeter × H) (Pa): the wall
    shear the container's vertical force balance asks for (quasi-static, leaving out the pull
    of the strand below the slot and inertia)."""
    w = window(ds)
    total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                  * ds.attrs["initial_height_m"])   # kg
    perimeter = float(ds.attrs["cup_perimeter_m"])
    inside = g * (total - ds.outflow_mass.values[w])
    return float(np.mean((inside - ds.bottom_force.values[w])
                         / (perimeter * ds.height.values[w])))


def table(rows) -> list[str]:
    out = ["| set-up | ε̇ top layer [1/s] | ε̇ volume inside [1/s] | compaction ρ/ρ₀ at the end | "
           "τ_walls [Pa] | τ from the force balance [Pa] | μ′_sim = τ/ε̇ [Pa·s] | "
           "τ/ε̇_volume [Pa·s] | μ′(2πε̇) [Pa·s] | η₀ [Pa·s] | out at the end | "
           "wall time [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, ds, wall in rows:
        n = ds.attrs["particles"]
        total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                      * ds.attrs["initial_height_m"])   # kg
        out.append(f"| {label} | {f(ds.flow_rate)} | {f(ds.flow_rate_volume)} | "
                   f"{f(ds.density_ratio[-1], 3)} | {f(ds.wall_shear_stress_mean)} | "
                   f"{f(force_balance_shear(ds))} | {f(ds.viscosity_walls)} | "
                   f"{f(ds.viscosity_walls_volume)} | {f(ds.heuristic_viscosity)} | "
                   f"{f(ds.zero_shear_viscosity)} | {int(ds.outflow_particles[-1])} of {n} "
                   f"({float(ds.outflow_mass[-1]) / total:.1%}) | {wall:.1f} |")
    return out


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for (label, ds, _), c in zip(rows, ("C0", "C1", "C2", "C3", "C4")):
        t = ds.time.values
        ax[0].plot(t, ds.height.values * 1e3, c, label=f"H top layer: {label}")
        ax[0].plot(t, ds.height_volume.values * 1e3, c + "--", label="H₀ × mass inside")
        ax[1].plot(t, ds.wall_shear_stress.values, c, label=label)
    ax[0].set(xlabel="t [s]", ylabel="H [mm]")
    ax[1].set(xlabel="t [s]", ylabel="τ_walls [Pa]")
    ax[0].legend(fontsize=6)
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def fragment(rows, load, commit) -> list[str]:
    d = rows[0][1]
    return [
        "### Flow out of the container (an outlet): the source's μ′_sim",
        "",
        f"Regenerate: `PYTHONPATH=. python benchmarks/gravity_outlet_report.py` (writes "
        "`results/process_outlet.md`, `results/process_outlet.png`; "
        f"{time.strftime('%Y-%m-%d', time.gmtime())}, commit {commit}, load average "
        f"{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the end, 2-core CPU shared with "
        "other runs, Taichi CPU f64). Scene `scenes/gravity_flow_outlet.toml`: the same Maxwell "
        f"fluid (η₀ = 110 Pa·s) as a random packing (φ = 0.55, λ = 1.2, 1 mm particles, "
        f"{d.attrs['particles']} particles, {d.attrs['bonds']} bonds), a cup 20 mm wide (x), "
        "5 mm deep (y), H₀ = 40 mm, a 10 mm slot along y through the middle of the bottom, "
        "side walls that end at the bottom, a catch floor 40 mm below, Hertz normal contacts "
        "between unbonded particles, masses × 100 (the weight real), 6 s, ε̇ over the "
        "window [1.5, 4.5] s.",
        "",
        *table(rows),
        "",
        "ε̇ (top layer): the source's |H(t₀) − H(t₁)|/(H₀(t₁ − t₀)) with H the mean height of "
        "the top layer's particles still inside; ε̇ (volume inside): the same with H = H₀ × the "
        "mass fraction still inside (the volume inside over the area at the initial bulk "
        "density), the drainage alone. \"wall on bottom\": the bottom's force over the weight "
        "at t = 1 s (the rest is on the side walls by friction, or falls through the slot).",
        "",
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="/tmp/tibpm_outlet_report")
    ap.add_argument("--page-only", action="store_true",
                    help="rebuild the page from the records already in --out")
    args = ap.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out = Path(args.out)
    rows = []
    for k, (label, over, keep) in enumerate(VARIANTS):
        ds, wall = run_variant(over, keep, out / f"v{k}", args.page_only)
        rows.append((label, ds, wall))
        print(label, f"{wall:.1f} s", flush=True)
    load = os.getloadavg()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    plot(rows, ROOT / "results" / "process_outlet.png")
    lines = fragment(rows, load, commit)
    (ROOT / "results" / "process_outlet.md").write_text("\n".join(lines) + "\n", "utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
