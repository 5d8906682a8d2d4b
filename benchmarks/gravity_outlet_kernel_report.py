"""The kernel-stress rows of results/process_outlet.md: scenes/gravity_flow_outlet_kernel.toml
(the outlet cup of scenes/gravity_flow_outlet.toml with the material carried by the kernel
stress, no bonds) at three particle radii: the scene's default (the regularised corrected
gradient, moment_floor 0.1, and the pressure bounded by the number density without memory),
then each mechanism taken back in turn (the bound with memory, J itself set to it; no moment
floor either, the term as it was before; the rate J alone); the bulk density inside when a
quarter of the mass has left (the runner's density_ratio), the outflow, ε̇, μ′_sim and the
wall time. Writes the
section after the marker below in results/process_outlet.md (benchmarks/gravity_outlet_report.py
keeps it when it rewrites the page above it), and results/process_outlet_kernel.png: ρ/ρ₀
against the mass out, a panel per variant.

    PYTHONPATH=. python benchmarks/gravity_outlet_kernel_report.py [--out DIR] [--page-only]
        [--radii 1.0 0.8 0.65] [--variants default memory plain rate]
        (repository root; radii in mm; --page-only --runs-commit C --runs-load L1 L5 L15
        rebuilds the section from runs made in parts)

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
PLOT = ROOT / "results" / "process_outlet_kernel.png"
#: the line from which this script owns the page
MARKER = "<!-- kernel-stress rows: benchmarks/gravity_outlet_kernel_report.py writes below -->"
RADII_MM = (1.0, 0.8, 0.65)
#: (tag, label, overrides)
VARIANTS = (("default", "default: moment floor 0.1, the pressure bounded by the number density",
             []),
            ("memory", "moment floor 0.1, J bounded by the number density (with memory)",
             ["kernel_stress.density_memory=true"]),
            ("plain", "no moment floor, J bounded by the number density (with memory)",
             ["kernel_stress.density_memory=true", "kernel_stress.moment_floor=0"]),
            ("rate", "moment floor 0.1, the rate J alone",
             ["kernel_stress.number_density=false"]))


def sound(ds) -> int:
    """Samples before the run went wrong: the first with the top layer above 1.2 H₀ or a J
    inside below 0.5 (particles thrown about), else all."""
    bad = np.flatnonzero((ds.height.values > 1.2 * float(ds.attrs["initial_height_m"]))
                         | (ds.volume_ratio_min.values < 0.5))
    return int(bad[0]) if len(bad) else len(ds.time)


def quarter_out(ds, fraction=0.25):
    """(index, reached) of the first sound sample with ``fraction`` of the mass out, else
    the last sound one."""
    total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                  * ds.attrs["initial_height_m"])
    n = sound(ds)
    hit = np.flatnonzero(ds.outflow_mass.values[:n] >= fraction * total)
    return (int(hit[0]), True) if len(hit) else (n - 1, False)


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
        return f" ({ds.attrs['status'].split(':')[0]} at t = {float(ds.time.values[-1]):.2f} s)"
    if not np.all(np.isfinite(x)) or float(np.abs(x).max()) > 10 * reach:
        return " (particles thrown out: unstable)"
    return ""


def f(x, digits=4):
    return f"{float(x):.{digits}g}"


def table(rows) -> list[str]:
    out = ["| J | radius [mm] | particles | steps | ρ/ρ₀ at 15 % out | ρ/ρ₀ at 25 % out | "
           "error ρ/ρ₀ − 1 at 25 % | t at 25 % out [s] | J min–max inside there | "
           "ε̇ top layer [1/s] | "
           "ε̇ volume inside [1/s] | τ_walls [Pa] | μ′_sim = τ/ε̇ [Pa·s] | μ′(2πε̇) [Pa·s] | "
           "out at the end | nearest-neighbour 5 % quantile / spacing at the end | "
           "wall time [s] | ms/step |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, radius, ds, wall in rows:
        i, reached = quarter_out(ds)
        n = int(ds.attrs["particles"])
        total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                      * ds.attrs["initial_height_m"])
        rho = float(ds.density_ratio.values[i])
        i15, reached15 = quarter_out(ds, 0.15)
        rho15 = f"{float(ds.density_ratio.values[i15]):.4f}" if reached15 else "not reached"
        rho25 = f"{rho:.4f}" if reached else (f"not reached ({rho:.4f} at t = "
                                              f"{float(ds.time.values[i]):.2f} s)")
        error = f"{rho - 1:+.4f}" if reached else "–"
        at = f"{float(ds.time.values[i]):.2f}" if reached else "–"
        pairs = f"{pairing(ds):.2f}" if not health(ds) else "–"
        out.append(f"| {label}{health(ds)} | {radius:g} | {n} | {int(ds.attrs['steps'])} | "
                   f"{rho15} | {rho25} | {error} | {at} | {float(ds.volume_ratio_min.values[i]):.4f}–"
                   f"{float(ds.volume_ratio_max.values[i]):.4f} | {f(ds.flow_rate)} | "
                   f"{f(ds.flow_rate_volume)} | {f(ds.wall_shear_stress_mean)} | "
                   f"{f(ds.viscosity_walls)} | {f(ds.heuristic_viscosity)} | "
                   f"{int(ds.outflow_particles[-1])} of {n} "
                   f"({float(ds.outflow_mass[-1]) / total:.1%}) | {pairs} | "
                   f"{wall:.1f} | {1e3 * wall / int(ds.attrs['steps']):.2f} |")
    return out


def out_fraction(ds) -> np.ndarray:
    """The mass fraction out of the cup at each sample (1)."""
    total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                  * ds.attrs["initial_height_m"])
    return ds.outflow_mass.values / total


def plot(rows, path=PLOT):
    """ρ/ρ₀ inside against the mass fraction out, one panel per variant, a line per radius
    (the sound samples only), the issue's ±2 % band and the quarter-out line."""
    import textwrap

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(label for label, *_ in rows))
    fig, axes = plt.subplots(1, len(labels), figsize=(3.4 * len(labels), 3.6), sharey=True,
                             squeeze=False)
    for ax, label in zip(axes[0], labels):
        for lab, radius, ds, _ in rows:
            if lab != label:
                continue
            n = sound(ds)
            ax.plot(100 * out_fraction(ds)[:n], ds.density_ratio.values[:n],
                    label=f"{radius:g} mm{' (unstable)' if health(ds) else ''}")
        ax.axhspan(0.98, 1.02, color="0.9", zorder=0)
        ax.axvline(25, color="0.6", lw=0.8, ls="--")
        ax.set_title(textwrap.fill(label, 42), fontsize=8)
        ax.set_xlabel("mass out [%]")
        ax.set_ylim(0.9, 1.1)
        ax.legend(fontsize=7, loc="upper left")
    axes[0][0].set_ylabel("ρ/ρ₀ inside")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fragment(rows, load, commit) -> list[str]:
    d = rows[0][2]
    return [
        MARKER,
        "",
        "### The kernel-stress material: gravity discharge at constant volume",
        "",
        "Regenerate: `PYTHONPATH=. python benchmarks/gravity_outlet_kernel_report.py` "
        f"(commit {commit}, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at the "
        "end, 2-core CPU shared with other runs, Taichi CPU f64; the wall times are the "
        "runs' own, under that load). Scene "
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
        "at t = 0, H the top layer's height, at the first sample (every 0.05 s) with 15 % and "
        "25 % of the mass out. The surface stays level (the top layer's mean height in five x "
        "bins within 0.4 mm at 1 mm particles) and the top layer on top, so ρ/ρ₀ − 1 is the "
        "compaction (positive) or dilation (negative) of the material inside; from sample to "
        "sample it scatters by about ±1 % (the top layer's particles move about).",
        "",
        "**The scene's default holds the density within 2 % at three resolutions**: at a "
        "quarter out ρ/ρ₀ = 0.984, 0.999 and 1.009 at 1, 0.8 and 0.65 mm (the issue's bound "
        "2 %; the bonded network 1.48), every run stable to the end with a third of the mass "
        "out, in 55, 80 and 156 s (the first row's time includes the scene's compile, about "
        "10 s: the next 1 mm rows took 36–44 s). The error does not fall with the resolution "
        "(−1.6, −0.06, +0.9 %): it is of the size of the sample-to-sample scatter, ±1 %, so "
        "these three runs bound it, they do not show an order. Past a quarter out the 1 mm "
        "column goes on dilating (0.97 at a third out), the finer ones less (0.99 and 1.005; "
        "results/process_outlet_kernel.png, ρ/ρ₀ against the mass out, a panel per row "
        "kind). Its two mechanisms:",
        "",
        "- *the pressure bounded by the number density* (`number_density = true`): each "
        "particle's pressure is −K ln J_p, J_p = min(J, S⁰/S), S = Σ V0_j W_ij on its present "
        "neighbours, so the pressure sees particles that pair up and fill the gaps between "
        "them, which the rate J (dJ/dt = J tr L) does not: with the rate J alone the column "
        "compacts 5.3–5.4 % by a quarter out at every resolution (1.053, 1.054, 1.054), though "
        "every J inside stays within 0.5 % of 1 and the nearest-neighbour distance's 5 % "
        "quantile falls from 0.97 spacing at rest to 0.31–0.38. Without memory "
        "(`density_memory = false`, the default) J_p is the step's only and J stays the rate's; "
        "with memory J itself is set to J_p, a ratchet (a neighbour passing close lowers J for "
        "good) that dilates the column a little more (0.981, 0.997, 1.005).",
        "- *the neighbour moment's eigenvalues floored at 0.1 of a full neighbourhood's* "
        "(`moment_floor = 0.1`): the corrected gradient B = A⁻¹, A = Σ V (x_j − x_i) ⊗ ∇W, "
        "with A's eigenvalues lifted to at least 0.1 × (2π/21) R³ (a flat free surface has "
        "0.5, an edge 0.37, so the gradient stays exact there). Without it (the rows 'no "
        "moment floor', the term as it was) the finer runs blow up at about a fifth out "
        "(0.8 mm at 3.17 s, 0.65 mm at 3.00 s with the neighbour list full): the drop below "
        "the slot thins into threads whose A is nearly singular (condition number 3257 at "
        "2.85 s in an earlier 0.65 mm run, 3–12 in the bulk), so B amplifies their stress "
        "without bound and pairs are thrown together; with the floor ‖B‖ ≤ 1/(0.1 A₀) and "
        "every run ends sound.",
        "",
        "What each costs per step (the ms/step column; the variants of one radius take the "
        "same steps): nothing that this shared machine resolves. At 0.8 mm the default's "
        "2.40 ms/step against 2.31 with memory and 2.60 with the rate J alone (no number-"
        "density sum), at 0.65 mm 3.80 against 3.86 and 3.76: the differences change sign and "
        "stay within 10 %, the runs' own wall times under the load stated above.",
        "",
        "The test (tests/scenes/test_gravity_flow_kernel.py: the 1 mm scene for 2.5 s, about "
        "14 % out, about 30 s) asserts the mean ρ/ρ₀ over the run's last third within 1 % "
        "(measured 1.0038; the rate J alone 1.035), every sample within 3 % (1.5 %), and Σ V0 J "
        "inside against the mass inside within 1 % (0.06 %), and that the scene's moment floor "
        "and density_memory reach the term. Planted (benchmarks/planted_faults.py, "
        "results/planted_faults.md): the bulk term off (K × 1e-6), the neighbour list never "
        "rebuilt, the moment floor or density_memory not passed to the term, and in the term "
        "itself the floor not lifted, lifted on every eigenvalue, the memory always on and the "
        "volumes taken from the rate J.",
        "",
        "μ′_sim = τ_walls/ε̇ is, as for the bonded network above, set by the friction and the "
        "lateral pressure, not by the fluid: τ_walls is 0.1 × the lateral pressure of a nearly "
        "incompressible material (0.16–0.86 Pa here, against 5.3 Pa for the bonded network, whose "
        "walls carry 36 % of the weight), and ε̇ is the drainage; μ′_sim = 2.6–12 Pa·s against "
        "μ′(2πε̇) = 110 Pa·s.",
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
    ap.add_argument("--variants", nargs="+", default=[v[0] for v in VARIANTS],
                    choices=[v[0] for v in VARIANTS], help="which rows (tags)")
    ap.add_argument("--runs-commit", help="with --page-only: the commit the runs were made at")
    ap.add_argument("--runs-load", type=float, nargs=3,
                    help="with --page-only: the load average at the end of the runs")
    args = ap.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    rows = []
    for tag, label, over in VARIANTS:
        if tag not in args.variants:
            continue
        for radius in args.radii:
            out = Path(args.out) / f"{tag}_{radius:g}mm"
            ds, wall = run_one(radius, over, out, args.page_only)
            rows.append((label, radius, ds, wall))
            print(label, radius, "mm", f"{wall:.1f} s", f"{int(ds.attrs['particles'])} "
                  f"particles", flush=True)
    load = args.runs_load or os.getloadavg()
    commit = args.runs_commit or subprocess.run(["git", "rev-parse", "--short", "HEAD"],
                                                cwd=ROOT, capture_output=True,
                                                text=True).stdout.strip()
    lines = fragment(rows, load, commit)
    write_page(lines)
    plot(rows)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
