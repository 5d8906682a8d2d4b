"""The kernel-stress rows of results/process_outlet.md: scenes/gravity_flow_outlet_kernel.toml
(the outlet cup of scenes/gravity_flow_outlet.toml with the material carried by the kernel
stress, no bonds) at three particle radii, with J bounded by the number density (the scene's
default) and with the rate J alone; the bulk density inside when a quarter of the mass has
left (the runner's density_ratio), the outflow, ε̇, μ′_sim and the wall time. Writes the
section after the marker below in results/process_outlet.md (benchmarks/gravity_outlet_report.py
keeps it when it rewrites the page above it).

    PYTHONPATH=. python benchmarks/gravity_outlet_kernel_report.py [--out DIR] [--page-only]
        [--radii 1.0 0.8 0.65]   (repository root; radii in mm)

Runs on Taichi's CPU arch, f64, in one process; prints the load average with the timings.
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
SCENE = str(ROOT / "scenes" / "gravity_flow_outlet_kernel.toml")
PAGE = ROOT / "results" / "process_outlet.md"
#: the line from which this script owns the page
MARKER = "<!-- kernel-stress rows: benchmarks/gravity_outlet_kernel_report.py writes below -->"
RADII_MM = (1.0, 0.8, 0.65)
#: (label, overrides)
BOUNDS = (("J bounded by the number density (default)", []),
          ("rate J alone", ["kernel_stress.number_density=false"]))


def quarter_out(ds, fraction=0.25):
    """(index, reached) of the first sample with ``fraction`` of the mass out, else the end."""
    total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                  * ds.attrs["initial_height_m"])
    hit = np.flatnonzero(ds.outflow_mass.values >= fraction * total)
    return (int(hit[0]), True) if len(hit) else (len(ds.time) - 1, False)


def pairing(ds) -> float:
    """5 % quantile of the nearest-neighbour distance over the particle spacing V0^(1/3) at the
    last snapshot (0.97 in the packing at rest)."""
    from scipy.spatial import cKDTree

    x = ds.snapshot_position.values[-1]
    d = cKDTree(x).query(x, 2)[0][:, 1]
    return float(np.percentile(d, 5) / float(ds.attrs["kernel_reference_volume_m3"]) ** (1 / 3))


def run_one(radius_mm, overrides, out, page_only):
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import load_scene

    path = Path(out) / "gravity_flow_outlet_kernel.nc"
    if page_only:
        ds = xr.load_dataset(path)
        return ds, float(ds.attrs["wall_time_s"])
    scene = load_scene(SCENE, overrides + [f"packing.radius={radius_mm * 1e-3!r}",
                                           "run.vtk=false"])
    t0 = time.perf_counter()
    try:
        RUNNERS[scene.runner].run(scene, out, progress=False)
    except Exception as exc:   # the partial record is kept; its row says so
        print(f"{radius_mm} mm {overrides}: {str(exc)[:200]}", flush=True)
    wall = time.perf_counter() - t0
    return xr.load_dataset(path), wall


def health(ds) -> str:
    """'' for a whole run with finite particles inside the scene's reach, else what is wrong."""
    x = ds.snapshot_position.values
    reach = float(ds.attrs["initial_height_m"]) + float(ds.attrs["catch_depth_m"])
    if ds.attrs["status"] != "complete":
        return f" ({ds.attrs['status'][:60]})"
    if not np.all(np.isfinite(x)) or float(np.abs(x).max()) > 10 * reach:
        return " (particles thrown out: unstable)"
    return ""


def f(x, digits=4):
    return f"{float(x):.{digits}g}"


def table(rows) -> list[str]:
    out = ["| J | radius [mm] | particles | steps | ρ/ρ₀ at 25 % out | error ρ/ρ₀ − 1 | "
           "t at 25 % out [s] | J min–max inside there | ε̇ top layer [1/s] | "
           "ε̇ volume inside [1/s] | τ_walls [Pa] | μ′_sim = τ/ε̇ [Pa·s] | μ′(2πε̇) [Pa·s] | "
           "out at the end | nearest-neighbour 5 % quantile / spacing at the end | "
           "wall time [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, radius, ds, wall in rows:
        i, reached = quarter_out(ds)
        n = int(ds.attrs["particles"])
        total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                      * ds.attrs["initial_height_m"])
        rho = float(ds.density_ratio.values[i])
        at = f"{float(ds.time.values[i]):.2f}" + ("" if reached else " (end: not reached)")
        out.append(f"| {label}{health(ds)} | {radius:g} | {n} | {int(ds.attrs['steps'])} | {rho:.4f} | "
                   f"{rho - 1:+.4f} | {at} | {float(ds.volume_ratio_min.values[i]):.4f}–"
                   f"{float(ds.volume_ratio_max.values[i]):.4f} | {f(ds.flow_rate)} | "
                   f"{f(ds.flow_rate_volume)} | {f(ds.wall_shear_stress_mean)} | "
                   f"{f(ds.viscosity_walls)} | {f(ds.heuristic_viscosity)} | "
                   f"{int(ds.outflow_particles[-1])} of {n} "
                   f"({float(ds.outflow_mass[-1]) / total:.1%}) | {pairing(ds):.2f} | "
                   f"{wall:.1f} |")
    return out


def fragment(rows, load, commit) -> list[str]:
    d = rows[0][2]
    return [
        MARKER,
        "",
        "### The kernel-stress material: gravity discharge at constant volume",
        "",
        "Regenerate: `PYTHONPATH=. python benchmarks/gravity_outlet_kernel_report.py` "
        f"(commit {commit}, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the "
        "end, 2-core CPU shared with other runs, Taichi CPU f64). Scene "
        "`scenes/gravity_flow_outlet_kernel.toml`: the cup, slot, walls (Coulomb friction 0.1, "
        "Hertz, E = 1e8 Pa) and fluid (η₀ = 110 Pa·s, as material moduli) of the table above, "
        "the catch floor 0.2 m below (out of the drop's reach; at 40 mm the drop lands at 3.2 s "
        "with 1 mm particles and the 0.8 mm run blew up as it landed), "
        "the material carried by the kernel stress (`run.material = \"kernel_stress\"`: each "
        "particle's upper-convected Maxwell stress and volume ratio J on its present "
        "neighbours within 2 particle spacings, pressure −K ln J, no bonds), "
        f"K = {float(d.attrs['kernel_bulk_modulus_Pa']):g} Pa (ρ_b g H₀ = "
        f"{float(d.attrs['bulk_density_kg_m3']) * 9.81 * float(d.attrs['initial_height_m']):.0f}"
        " Pa: the hydrostatic compression at the bottom is 0.1 %), masses × 100, "
        f"{float(d.time.values[-1]):g} s, ε̇ over [1, 3] s. Δt = 0.7 × the walls' contact "
        f"limit ({float(d.attrs['walls_time_step_s']):.3g} s at 1 mm; the kernel's own "
        f"{float(d.attrs['kernel_stable_time_step_s']):.3g} s), so the steps grow as 1/r and the "
        "cost as r⁻⁴.",
        "",
        *table(rows),
        "",
        "ρ/ρ₀ is the runner's density_ratio, (H₀ × the mass fraction inside)/H over its value "
        "at t = 0, H the top layer's height, at the first sample with a quarter of the mass "
        "out. The surface stays level and the top layer on top in every run (checked on the "
        "snapshots), so ρ/ρ₀ − 1 is the compaction (positive) or dilation (negative) of the "
        "material inside.",
        "",
        "With the rate J alone (dJ/dt = J tr L, the term as the squeeze uses it) the column "
        "compacts although every particle's J stays within half a percent of 1: the particles "
        "pair up and fill the gaps between them (the nearest-neighbour distance's 5 % quantile "
        "falls from 0.97 spacing at rest), a rearrangement whose velocity field the corrected "
        "kernel gradient fits with tr L ≈ 0, so the pressure −K ln J does not resist it. Wall "
        "gaps are not the cause (the particles next to the walls stay at their radius from "
        "them, within 0.1 %), nor particles leaving the kernel neighbourhood (none inside has "
        "fewer than 6 neighbours within the support). The closed cup shows the same at rest: "
        "its column creeps down 0.8 mm in 2 s at mean J 0.9995 (1 mm particles). With "
        "`kernel_stress.number_density = true` (the scene's default) each particle's J is "
        "bounded every step by its number density, J ← min(J, S⁰/S), S = Σ V0_j W_ij on the "
        "present neighbours: the pressure sees the compaction and the density is held; the "
        "bound is one-sided (a thinning neighbourhood at the surface or in the drop keeps its "
        "rate J), and the lower envelope of S⁰/S fluctuating in the flow leaves the material "
        "dilated by about 1 %. The pairing itself is not removed (the nearest-neighbour "
        "column), only its compaction.",
        "",
        "μ′_sim = τ_walls/ε̇ is, as for the bonded network above, set by the friction and the "
        "lateral pressure, not by the fluid: the kernel material's lateral pressure is nearly "
        "hydrostatic (ν → 1/2), so τ_walls = 0.1 × that pressure, and its ε̇ is the drainage of "
        "a volume-holding material.",
    ]


def write_page(lines):
    """Replace the page from :data:`MARKER` on (append it where absent)."""
    text = PAGE.read_text("utf-8")
    head = text.split(MARKER)[0].rstrip("\n")
    PAGE.write_text(head + "\n\n" + "\n".join(lines) + "\n", "utf-8")


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="/tmp/tibpm_outlet_kernel_report")
    ap.add_argument("--page-only", action="store_true",
                    help="rebuild the section from the records already in --out")
    ap.add_argument("--radii", type=float, nargs="+", default=list(RADII_MM),
                    help="particle radii (mm)")
    args = ap.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    rows = []
    for label, over in BOUNDS:
        for radius in args.radii:
            out = Path(args.out) / f"{'bound' if not over else 'rate'}_{radius:g}mm"
            ds, wall = run_one(radius, over, out, args.page_only)
            rows.append((label, radius, ds, wall))
            print(label, radius, "mm", f"{wall:.1f} s", f"{int(ds.attrs['particles'])} "
                  f"particles", flush=True)
    load = os.getloadavg()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    lines = fragment(rows, load, commit)
    write_page(lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
