"""Regenerate results/flow.md and results/flow.png: lubricated squeeze flow (scene
``squeeze_flow`` with its default material, the kernel stress) of the gravity_flow Maxwell fluid
(η₀ = 110 Pa·s, material moduli) from h₀ = 10 mm to h/h₀ = 0.4 at 2 mm/s: F h²/(3 v V₀) against
the Lodge fluid of the same history and η₀, the volume, at four resolutions of the cubic lattice
and on a random packing, with the error against run time; and the same at 6³ with a ten times
softer bulk modulus and with masses × 10 instead of × 100.

    PYTHONPATH=. python benchmarks/flow_kernel_report.py [--out DIR] [--page-only] [--only TAG,..]

Runs on Taichi's CPU arch, f64, in one process; prints the load average with the timings.
(The bonded network's page: benchmarks/flow_report.py, results/flow_bonds.md.)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
GAPS = ("90", "70", "50", "40")
#: the window of the error columns, h/h₀ (the plate's start rings before it at masses × 100)
WINDOW = (0.9, 0.4)


def cubic(n: int) -> list[str]:
    """Overrides of a cubic lattice n a side filling the 10 mm box."""
    return [f"packing.cells=[{n}, {n}, {n}]", f"packing.radius={5e-3 / n!r}"]


RANDOM = ['packing.kind="random"', "packing.box=[10e-3, 10e-3, 10e-3]",
          "packing.solid_fraction=0.55", "packing.radius=0.6e-3"]
#: (label, tag, overrides)
VARIANTS = (
    ("cubic 6³", "k6", cubic(6)),
    ("cubic 8³", "k8", cubic(8)),
    ("cubic 10³ (default)", "k10", cubic(10)),
    ("cubic 12³", "k12", cubic(12)),
    ("random φ = 0.55, d = 1.2 mm", "krandom", RANDOM),
    ("cubic 6³, K = 2e4 Pa", "k6soft", cubic(6) + ["kernel_stress.bulk_modulus=2e4"]),
    ("cubic 6³, masses × 10", "k6mass10", cubic(6) + ["run.mass_scaling=10"]),
)


def run_variant(tag, overrides, out: Path, page_only: bool):
    """(record, wall time s) of the squeeze with ``overrides``."""
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import load_scene

    folder = out / tag
    if not page_only:
        scene = load_scene("squeeze_flow", overrides)
        t0 = time.perf_counter()
        RUNNERS[scene.runner].run(scene, folder, progress=False)
        (folder / "wall_time").write_text(f"{time.perf_counter() - t0}\n")
    ds = xr.open_dataset(folder / "squeeze_flow.nc").load()
    return ds, float((folder / "wall_time").read_text())


def errors(ds) -> tuple[float, float, float]:
    """(max |F/F_Lodge − 1|, max |η_app/η₀ − 1|, max |V/V₀ − 1|) over h/h₀ in WINDOW (the
    volume over the whole run)."""
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    inside = (ratio <= WINDOW[0] + 1e-9) & (ratio >= WINDOW[1] - 1e-9)
    force, lodge = ds.plate_force.values[inside], ds.plate_force_lodge.values[inside]
    newton = ds.plate_force_newtonian.values[inside]
    return (float(np.max(np.abs(force / lodge - 1))), float(np.max(np.abs(force / newton - 1))),
            float(ds.volume_deviation_max))


def row(label, ds, wall) -> str:
    eta = [f"{float(ds[f'apparent_viscosity_at_{g}']):.2f}" for g in GAPS]
    lodge, newton, volume = errors(ds)
    return (f"| {label} | {ds.attrs['particles']} | {' | '.join(eta)} | {100 * lodge:.2f} | "
            f"{100 * newton:.2f} | {100 * volume:.3f} | {ds.attrs['steps']} | "
            f"{1e3 * ds.attrs['seconds_per_step']:.2f} | {wall:.0f} |")


def plot(records, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    for label, ds, _ in records:
        ratio = ds.gap.values / ds.attrs["initial_gap_m"]
        a.plot(ratio[1:], ds.apparent_viscosity.values[1:], label=label)
    ds = records[0][1]
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    lodge = ds.plate_force_lodge.values * ds.gap.values ** 2 / (
        3 * ds.attrs["plate_speed_m_s"] * ds.attrs["initial_volume_m3"])
    a.plot(ratio[1:], lodge[1:], "k--", label="Lodge (exact)")
    a.axhline(110.0, color="k", lw=0.8, label="η₀")
    a.set(xlabel="h/h₀", ylabel="F h²/(3 v V₀) [Pa·s]", ylim=(95, 125), xlim=(1.0, 0.4))
    a.legend(fontsize=6)
    for label, ds, wall in records:
        if label.startswith("cubic") and "," not in label:
            b.loglog(wall, 100 * errors(ds)[0], "o")
            b.annotate(label.split()[1], (wall, 100 * errors(ds)[0]), fontsize=7)
    b.set(xlabel="wall time [s]", ylabel="max |F/F_Lodge − 1|, h/h₀ 0.9–0.4 [%]")
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "out" / "flow_kernel_report"))
    parser.add_argument("--page-only", action="store_true", help="read the records back")
    parser.add_argument("--only", default="", help="comma-separated tags to run (the others "
                                                   "read back)")
    args = parser.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out, only = Path(args.out), set(filter(None, args.only.split(",")))
    records, lines = [], []
    for label, tag, overrides in VARIANTS:
        ds, wall = run_variant(tag, overrides, out, args.page_only or (only and tag not in only))
        records.append((label, ds, wall))
        lines.append(row(label, ds, wall))
        print(lines[-1], flush=True)
    lodge = [f"{float(records[0][1][f'apparent_viscosity_lodge_at_{g}']):.2f}" for g in GAPS]
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    plot(records, ROOT / "results" / "flow.png")
    page = PAGE.format(commit=commit, load=load, rows="\n".join(lines), lodge=" | ".join(lodge))
    (ROOT / "results" / "flow.md").write_text(page, encoding="utf-8")
    print(page)


PAGE = """### Lubricated squeeze flow at large strain (scene `squeeze_flow`, the kernel-stress material)

Regenerate: `PYTHONPATH=. python benchmarks/flow_kernel_report.py` (writes `results/flow.md`,
`results/flow.png`; commit {commit}, load average {load} at the end, 2-core CPU shared with
other runs, Taichi CPU f64). The gravity_flow Maxwell fluid (G = [2000, 20000] Pa,
μ = [80, 30] Pa·s as material moduli, η₀ = 110 Pa·s) as the kernel-stress material
(`run.material = "kernel_stress"`, the default: each particle's upper-convected Maxwell stress
per arm and volume ratio on its neighbours within 2 spacings, K = 2e5 Pa; no bonds), a box
10 mm a side between the term's two mirror planes (frictionless plates), the top one moving
down at 2 mm/s (τ_i ε̇ ≤ 0.02) to h/h₀ = 0.4, masses × 100, Δt 0.7 of the term's stable step.

| set-up | particles | F h²/(3vV₀) at h/h₀ = 0.9 [Pa·s] | 0.7 | 0.5 | 0.4 | max \\|F/F_Lodge − 1\\| [%] | max \\|F/F_Newton − 1\\| [%] | max \\|V/V₀ − 1\\| [%] | steps | ms/step | wall [s] |
|---|---|---|---|---|---|---|---|---|---|---|---|
{rows}
| exact: Lodge (upper-convected Maxwell) | | {lodge} | | | | | | | |
| exact: incompressible Newtonian | | 110 | 110 | 110 | 110 | | | | | | |

The error columns are the largest over h/h₀ from 0.9 to 0.4 (Hencky strain 0.11–0.92), against
the Lodge fluid of the same history (the exact answer of this law at every strain) and against
the incompressible Newtonian fluid of η₀ (which the Lodge fluid approaches as Wi → 0; it lies
1.3–2.7 % above the Lodge fluid here). V: Σ V0_i J_i, each particle's share of the box at rest
times the volume ratio it carries (dJ/dt = J tr L_i). The must-show asks F h²/(3vV₀) within 5 %
of η₀ from h/h₀ = 0.9 to 0.4 and V within 2 % of V₀. The plot's right panel is the error
against the run's wall time at the four lattice resolutions.
"""


if __name__ == "__main__":
    main()
