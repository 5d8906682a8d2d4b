"""Regenerate results/flow.md and results/flow.png: lubricated squeeze flow (scene
``squeeze_flow`` with its default material, the kernel stress) of the gravity_flow Maxwell fluid
(η₀ = 110 Pa·s, material moduli) from h₀ = 10 mm to h/h₀ = 0.4 at 2 mm/s: F h²/(3 v V₀) against
the Lodge fluid of the same history and η₀, the volume, at four resolutions of the cubic lattice
and on a random packing, with the error against run time; and the same at 6³ with a ten times
softer bulk modulus and with masses × 10 instead of × 100. Then material 1
(scenes/squeeze_flow_material1_kernel.toml, ν = 0.49, real density): the plate stress against
the exact 3∫G(t − s) ε̇ ds to 3 % strain at three resolutions, and beside the multi-mode Lodge
fluid to h/h₀ = 0.5.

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
    ("random φ = 0.55, d = 1.2 mm, Δt 0.35 of the estimate", "krandom",
     RANDOM + ["time.safety_factor=0.35"]),
    ("cubic 6³, K = 2e4 Pa", "k6soft", cubic(6) + ["kernel_stress.bulk_modulus=2e4"]),
    ("cubic 6³, masses × 10", "k6mass10", cubic(6) + ["run.mass_scaling=10"]),
)


MATERIAL1 = str(ROOT / "scenes" / "squeeze_flow_material1_kernel.toml")
H0_MATERIAL1 = 7.5e-3
#: engineering strains of the small-strain columns; the large-strain gap ratios
STRAINS = (0.005, 0.01, 0.02, 0.03)
LARGE_GAPS = (0.97, 0.9, 0.8, 0.7, 0.6, 0.5)


def material1(n: int, gap: float) -> list[str]:
    """Overrides of material 1's cube n a side (h₀ = 7.5 mm) squeezed to h/h₀ = gap."""
    return [f"packing.cells=[{n}, {n}, {n}]", f"packing.radius={H0_MATERIAL1 / (2 * n)!r}",
            f"run.final_gap_ratio={gap!r}"]


#: (label, tag, overrides) of material 1: small strain to 3 %, large to h/h₀ = 0.5
MATERIAL1_VARIANTS = tuple((f"cubic {n}³", f"m1small{n}", material1(n, 0.97))
                           for n in (4, 8, 12)) + (
    ("cubic 8³, to h/h₀ = 0.5, masses × 100", "m1large8",
     material1(8, 0.5) + ["run.mass_scaling=100"]),)


def run_variant(tag, overrides, out: Path, page_only: bool, scene_file="squeeze_flow"):
    """(record, wall time s) of the squeeze with ``overrides``."""
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import load_scene

    folder = out / tag
    if not page_only:
        scene = load_scene(scene_file, overrides)
        t0 = time.perf_counter()
        RUNNERS[scene.runner].run(scene, folder, progress=False)
        (folder / "wall_time").write_text(f"{time.perf_counter() - t0}\n")
        (folder / "commit").write_text(head_commit() + "\n")
    ds = xr.open_dataset(next(folder.glob("*.nc"))).load()
    ds.attrs["measured_at_commit"] = (folder / "commit").read_text().strip()
    return ds, float((folder / "wall_time").read_text())


def head_commit() -> str:
    return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                          capture_output=True, text=True).stdout.strip()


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
            f"{1e3 * ds.attrs['seconds_per_step']:.2f} | {wall:.0f} | "
            f"{ds.attrs['measured_at_commit']} |")


def material1_stresses(ds):
    """(ε (S,), σ (S,) Pa measured, 3∫Gε̇ ds, the exact answer at the run's K, the Lodge
    fluid's): σ = F h/V₀, ε = v t/h₀."""
    from tibpm.mechanics import squeeze_theory as sq
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes.squeeze_flow import material_moduli

    k, mu, k_e = material_moduli(load_scene(MATERIAL1))
    t, h = ds.time.values, ds.gap.values
    v, h0 = ds.attrs["plate_speed_m_s"], ds.attrs["initial_gap_m"]
    sigma = ds.plate_force.values * h / ds.attrs["initial_volume_m3"]
    bulk = ds.attrs["kernel_bulk_modulus_Pa"]
    return (v * t / h0, sigma, sq.linear_stress(k, mu, k_e, h0, v, t),
            sq.linear_stress_elastic_bulk(k, mu, k_e, bulk, h0, v, t, bond_bulk=0.0),
            sq.lodge_stress(k, mu, k_e, h0, v, t))


def material1_small_row(label, ds, wall) -> str:
    eps, sigma, linear, at_k, _ = material1_stresses(ds)
    cells, worst = [], 0.0
    for e in STRAINS:
        cells.append(f"{100 * (np.interp(e, eps, sigma) / np.interp(e, eps, linear) - 1):+.2f}")
    window = (eps >= STRAINS[0] - 1e-12) & (eps <= STRAINS[-1] + 1e-12)
    worst = float(np.max(np.abs(sigma[window] / linear[window] - 1)))
    exact = [f"{100 * (np.interp(e, eps, at_k) / np.interp(e, eps, linear) - 1):+.2f}"
             for e in (STRAINS[0], STRAINS[-1])]
    return (f"| {label} | {ds.attrs['particles']} | {ds.attrs['steps']} | "
            f"{ds.attrs['time_step_s']:.3g} | {ds.attrs['kernel_bulk_modulus_Pa']:.4g} | "
            f"{' | '.join(cells)} | {100 * worst:.2f} | {' / '.join(exact)} | "
            f"{100 * float(ds.volume_deviation_max):.3f} | {wall:.0f} | "
            f"{ds.attrs['measured_at_commit']} |")


def material1_large_row(label, ds, wall) -> str:
    eps, sigma, linear, _, lodge = material1_stresses(ds)
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    cells = []
    for g in LARGE_GAPS:
        k = int(np.argmin(np.abs(ratio - g)))
        cells.append(f"{sigma[k]:.0f} / {lodge[k]:.0f} ({100 * (sigma[k] / lodge[k] - 1):+.1f} %)")
    return (f"| {label} | {ds.attrs['particles']} | {ds.attrs['steps']} | {' | '.join(cells)} | "
            f"{100 * float(ds.volume_deviation_max):.3f} | {wall:.0f} | "
            f"{ds.attrs['measured_at_commit']} |")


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
    small, large = [], []
    for label, tag, overrides in MATERIAL1_VARIANTS:
        ds, wall = run_variant(tag, overrides, out, args.page_only or (only and tag not in only),
                               MATERIAL1)
        line = (material1_large_row if "large" in tag else material1_small_row)(label, ds, wall)
        (large if "large" in tag else small).append(line)
        print(line, flush=True)
    lodge = [f"{float(records[0][1][f'apparent_viscosity_lodge_at_{g}']):.2f}" for g in GAPS]
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = head_commit()
    plot(records, ROOT / "results" / "flow.png")
    page = PAGE.format(commit=commit, load=load, rows="\n".join(lines), lodge=" | ".join(lodge),
                       small="\n".join(small), large="\n".join(large),
                       strains=" | ".join(f"{100 * e:g} %" for e in STRAINS),
                       gaps=" | ".join(f"h/h₀ = {g:g}" for g in LARGE_GAPS),
                       rule="|---" * (6 + len(LARGE_GAPS)))
    (ROOT / "results" / "flow.md").write_text(page, encoding="utf-8")
    print(page)


PAGE = """### Lubricated squeeze flow at large strain (scene `squeeze_flow`, the kernel-stress material)

Regenerate: `PYTHONPATH=. python benchmarks/flow_kernel_report.py` (writes `results/flow.md`,
`results/flow.png`; page at commit {commit}, each row's run at the commit in its last column,
load average {load} at the end, 2-core CPU shared with other runs (load 3–7 during the runs),
Taichi CPU f64). The gravity_flow Maxwell fluid (G = [2000, 20000] Pa,
μ = [80, 30] Pa·s as material moduli, η₀ = 110 Pa·s) as the kernel-stress material
(`run.material = "kernel_stress"`, the default: each particle's upper-convected Maxwell stress
per arm and volume ratio on its neighbours within 2 spacings, K = 2e5 Pa; no bonds), a box
10 mm a side between the term's two mirror planes (frictionless plates), the top one moving
down at 2 mm/s (τ_i ε̇ ≤ 0.02) to h/h₀ = 0.4, masses × 100, Δt 0.7 of the term's stable step
(the random packing at 0.35: at 0.7 a particle where the lateral surface meets a plate, with 15
neighbours, rings in its volume ratio from the start and goes unstable at h/h₀ = 0.47; its
corrected gradient, larger than in the bulk, makes its own stable step shorter than the
estimate, which takes the bulk's).

| set-up | particles | F h²/(3vV₀) at h/h₀ = 0.9 [Pa·s] | 0.7 | 0.5 | 0.4 | max \\|F/F_Lodge − 1\\| [%] | max \\|F/F_Newton − 1\\| [%] | max \\|V/V₀ − 1\\| [%] | steps | ms/step | wall [s] | run at |
|---|---|---|---|---|---|---|---|---|---|---|---|---|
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

What the rows show (at the commits named): on the cubic lattice the material is the Lodge
fluid to 0.35, 0.22, 0.11 and 0.10 % at 6³ to 12³, and so within 2.7 % of η₀; what is left at
6³ is the plate's start ringing at masses × 100 (0.02 % at masses × 10, ten times the steps),
and a ten times softer K moves the volume ten times (0.28 %) and the force 0.3 %. The random
packing misses: 6–14 % below the Lodge fluid, with its volume held (0.02 %); the cause is not
isolated here (on an irregular packing a uniform stress leaves the interior particles a
residual force, Σ_j V_j (B_i + B_j)∇W_ij ≠ 0, so the flow is not affine; pairs that close up,
which J, a rate, does not see, are the other candidate). The ms/step column ran beside other
jobs (load 3–7).

**Material 1** (`scenes/squeeze_flow_material1_kernel.toml`: k = [3067, 13890, 3.98e6,
4065.6] Pa, μ = [3711, 108.7, 63.1, 373.4] Pa·s, k_e = 7422.8 Pa as the kernel material's arms,
K from ν = 0.49 at |G*| of 335 rad/s = 2π/18.75 ms, the 3 % window), a cube h₀ = 7.5 mm, the
top mirror plane moving down at 0.012 m/s, real density. σ = F h/V₀ (the material reaches the
planes; V held), ε = v t/h₀. Small strain: σ/(3∫G(t − s) ε̇ ds) − 1 in per cent (the must-show:
within 2 % up to 3 %), its largest magnitude from 0.5 to 3 %, and beside it the exact linear
answer at the run's K (`linear_stress_elastic_bulk`, no shear share in the bulk) over 3∫Gε̇ ds:

| packing | particles | steps | Δt [s] | K [Pa] | {strains} | max 0.5–3 % [%] | exact at K, 0.5 / 3 % [%] | max \|V/V₀ − 1\| [%] | wall [s] | run at |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
{small}

Within 0.47 % of 3∫Gε̇ ds from 0.5 to 3 % strain at every resolution (the must-show: 2 %);
the exact answer at the run's finite K lies 0.37–0.63 % below 3∫Gε̇ ds, and the measured
stress climbs above it by 3 % strain as the Lodge fluid does (+0.75 % over the linear answer at
3 %). Large strain, reported: σ measured / the multi-mode Lodge (upper-convected Maxwell)
fluid's, Pa (the Lodge fluid incompressible; ν = 0.49 lets the volume change by 0.6 % and the
stress falls to 1.1 % below it by h/h₀ = 0.5):

| packing | particles | steps | {gaps} | max \|V/V₀ − 1\| [%] | wall [s] | run at |
{rule}|
{large}

### The other flows at constant volume

- Gravity discharge (`scenes/gravity_flow_outlet_kernel.toml`): the bulk density inside
  against the mass out at three particle radii, each mechanism of the term taken back in turn,
  with run times and ms/step: the last section of [process_outlet.md](process_outlet.md) and
  the figure below.
- Die extrusion (`scenes/extrusion_die_kernel.toml`): the extrudate's volume flow against the
  piston's swept rate and the barrel's density at three resolutions:
  [extrusion_die.md](extrusion_die.md).
- The bonded network in squeeze flow (the flowing nodal-volume term, bond renewal) and what each
  mechanism costs per step: [flow_bonds.md](flow_bonds.md).

![The bulk density inside the cup against the mass out](process_outlet_kernel.png)
"""


if __name__ == "__main__":
    main()
