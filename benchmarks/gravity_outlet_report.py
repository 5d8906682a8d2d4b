"""Regenerate results/process_outlet.md and results/process_outlet.png: the gravity flow out of
a container (scenes/gravity_flow_outlet.toml), the source's μ′_sim = τ_walls/ε̇ with ε̇ =
|H₀ − H₁|/(H₀(t₁ − t₀)) beside μ′(2πε̇) and η₀, with the bond-based volumetric term (the
scene's default) and without it, and with frictionless walls. benchmarks/process_report.py
appends the fragment to results/process.md. The page's kernel-stress section (from its marker
on) is benchmarks/gravity_outlet_kernel_report.py's and is kept.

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
            ("no volumetric term, friction 0.1, 2 s (4 s: empty at 2.3 s)",
             ["run.duration=2.0"], False),
            ("bond-based term, frictionless walls", ["run.wall_friction=0.0"], True),
            ("bond-based term, friction 0.3", ["run.wall_friction=0.3"], True),
            ("bond-based term, friction 0.1, particle contacts",
             ["run.particle_contacts=true"], True),
            ("bond-based term, friction 0.1, particle contacts, 14 mm slot",
             ["run.particle_contacts=true", "run.orifice=14e-3"], True))


def run_variant(overrides, keep_term, out, page_only=False):
    """(record, wall time s) of the outlet scene with ``overrides``; without ``keep_term`` its
    [volumetric] section is dropped (``page_only``: read the record in ``out`` back)."""
    from tibpm.scenes.loader import load_scene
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
    """Mean over the window of (weight − bottom force − floor force)/(perimeter × H) (Pa): the
    wall shear the vertical force balance of the whole sample asks for (quasi-static; the
    strand below the slot hangs from the column, so its weight is in the bottom's force
    until it rests on the floor)."""
    w = window(ds)
    weight = g * float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                       * ds.attrs["initial_height_m"])   # N
    w &= ds.height.values > 0
    rest = weight - ds.bottom_force.values[w] - ds.floor_force.values[w]
    return float(np.mean(rest / (float(ds.attrs["cup_perimeter_m"]) * ds.height.values[w])))


def last_compaction(ds, fraction=0.25) -> float:
    """ρ/ρ₀ at the first sample with ``fraction`` of the mass out, else at the end (so the
    rows compare at the same drainage where they reach it)."""
    total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                  * ds.attrs["initial_height_m"])
    hit = np.flatnonzero(ds.outflow_mass.values >= fraction * total)
    return float(ds.density_ratio.values[hit[0] if len(hit) else -1])


def surface_step(ds) -> float:
    """Largest |mean top-layer centre height over the slot − beside it| (m) over the
    snapshots (the top layer: centres within a mean diameter of the highest at t = 0, still
    inside; over the slot: |x − the cup's centre| < the orifice/2)."""
    x, r = ds.snapshot_position.values, ds.radius.values
    lo = float((x[0, :, 2] - r).min())
    z0 = x[0, :, 2]
    top = z0 >= z0.max() - 2 * r.mean()
    xc = 0.5 * ((x[0, :, 0] - r).min() + (x[0, :, 0] + r).max())
    steps = []
    for k in range(len(x)):
        s = top & (x[k, :, 2] > lo)
        over = s & (np.abs(x[k, :, 0] - xc) < 0.5 * float(ds.attrs["orifice_m"]))
        if over.any() and (s & ~over).any():
            steps.append(abs(x[k, over, 2].mean() - x[k, s & ~over, 2].mean()))
    return float(max(steps))


def shear_factor() -> float:
    """C55 per unit law modulus of the scene's packing (periodic bulk, static
    homogenisation): the network's x–z shear viscosity over η₀."""
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import cup as process

    _, c = process.uniaxial_strain_factor(load_scene(SCENE))
    return float(c[4, 4])


def slit_estimate(ds, c55, t_range=None, g=9.81) -> float:
    """ε̇ (1/s) of the Stokes flux through a slit of width w in a thin wall (Hasimoto 1958:
    Q = π w² Δp/(32 η) per unit length), Δp = ρ_b g H̄ the head (H̄ the mean top-layer
    height over ``t_range`` s, default the window), η = C55 η₀, ε̇ = Q/(W H₀), W the cup's
    width: the drainage of an incompressible Newtonian fluid with frictionless walls, no
    pull of what hangs below the slot."""
    t = ds.time.values
    w = window(ds) if t_range is None else (t >= t_range[0]) & (t <= t_range[1])
    a, p = float(ds.attrs["cup_area_m2"]), float(ds.attrs["cup_perimeter_m"])
    half = 0.5 * p
    width = 0.5 * (half + np.sqrt(half ** 2 - 4 * a))   # the larger side (x)
    head = float(ds.attrs["bulk_density_kg_m3"]) * g * float(np.mean(ds.height.values[w]))
    eta = c55 * float(ds.zero_shear_viscosity)
    q = np.pi * float(ds.attrs["orifice_m"]) ** 2 * head / (32 * eta)
    return float(q / (width * float(ds.attrs["initial_height_m"])))


def outflow_in(ds, t0, t1) -> int:
    """Particles that left between the samples nearest t0 and t1 (s)."""
    t = ds.time.values
    i0, i1 = int(np.argmin(abs(t - t0))), int(np.argmin(abs(t - t1)))
    return int(ds.outflow_particles.values[i1] - ds.outflow_particles.values[i0])


def early_rate(ds, t1=0.5) -> float:
    """ε̇ of the volume inside over [0, t1] s."""
    t = ds.time.values
    i = int(np.argmin(abs(t - t1)))
    return float((ds.height_volume.values[0] - ds.height_volume.values[i])
                 / (float(ds.attrs["initial_height_m"]) * t[i]))


def table(rows) -> list[str]:
    out = ["| set-up | ε̇ top layer [1/s] | ε̇ volume inside [1/s] | "
           "ρ/ρ₀ at 25 % out (or the end) | "
           "τ_walls [Pa] | τ from the force balance [Pa] | μ′_sim = τ/ε̇ [Pa·s] | "
           "τ/ε̇_volume [Pa·s] | μ′(2πε̇) [Pa·s] | η₀ [Pa·s] | out at the end | "
           "wall time [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, ds, wall in rows:
        n = ds.attrs["particles"]
        total = float(ds.attrs["bulk_density_kg_m3"] * ds.attrs["cup_area_m2"]
                      * ds.attrs["initial_height_m"])   # kg
        out.append(f"| {label} | {f(ds.flow_rate)} | {f(ds.flow_rate_volume)} | "
                   f"{f(last_compaction(ds), 3)} | {f(ds.wall_shear_stress_mean)} | "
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
    for (label, ds, _), c in zip(rows, ("C0", "C1", "C2", "C3", "C4", "C5")):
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
        "side walls that end at the bottom, a catch floor 40 mm below, masses × 100 (the "
        "weight real), 4 s, ε̇ over the window [1, 3] s.",
        "",
        *table(rows),
        "",
        "ε̇ top layer: the source's |H(t₀) − H(t₁)|/(H₀(t₁ − t₀)) with H the mean height of "
        "the top layer's particles still inside (the surface stays level: over the slot and "
        "beside it the top layer's mean centre heights differ by at most "
        f"{max(surface_step(ds) for _, ds, _ in rows) * 1e3:.2f} mm at the snapshots, 0, "
        "1/3, 2/3 and all of the run, in every row); ε̇ volume "
        "inside: the same with H = H₀ × the mass fraction still inside (the volume inside over "
        "the area at the initial bulk density), the drainage alone; ρ/ρ₀ = (their ratio)/(its "
        "value at t = 0), the bulk density inside over the initial one. τ from the force "
        "balance: (weight − bottom force − floor force)/(perimeter × H), the walls' share of "
        "the weight, over the window.",
        "",
        *explanation(rows),
        "",
    ]


def explanation(rows) -> list[str]:
    """The paragraphs under the table, their numbers from the records."""
    (_, d, _), (_, n, _), (_, free, _), (_, rough, _), (_, touch, _), (_, wide, _) = rows
    c55 = shear_factor()
    est = slit_estimate(free, c55, (0.0, 0.5))
    bal = abs(force_balance_shear(d) / float(d.wall_shear_stress_mean) - 1)
    bal3 = abs(force_balance_shear(rough) / float(rough.wall_shear_stress_mean) - 1)
    weight = 9.81 * float(d.attrs["bulk_density_kg_m3"] * d.attrs["cup_area_m2"]
                          * d.attrs["initial_height_m"])
    w = window(d)
    share = float(np.mean(d.side_force_z.values[w])) / weight
    return [
        "It flows: in the default run "
        f"{float(d.outflow_mass[-1]) / (weight / 9.81):.0%} of the mass has left through the "
        f"slot by {float(d.time[-1]):.1f} s, faster as it goes (the material below the slot "
        "hangs from the column as a drop, bonded to it, and its weight pulls: the bottom "
        "carries it; "
        + ("the drop had not reached the catch floor" if float(d.floor_force.max()) <= 0 else
           "part of it rests on the catch floor")
        + "), so ε̇ depends on the window (without the term the cup empties in 2.3 s; its row "
        "runs 2 s, window [0.5, 1.5] s). It does not flow at constant volume: when a quarter "
        "of the mass has left, the "
        f"bulk density inside is ρ/ρ₀ = {last_compaction(d):.2f} with the bond-based term "
        f"(ν = 0.45) and {last_compaction(n):.2f} without it, so the top layer falls "
        f"{float(d.flow_rate) / float(d.flow_rate_volume):.1f}× faster than the volume inside "
        "drains. The term reads the dilatation from the bonds' stretch, and the column compacts "
        "by bonds turning at nearly unchanged length (non-affine folding; "
        "`results/volumetric.md` saw the term's bulk response relax away by non-affine motion "
        "on a random packing) and by particles passing through each other (there are no "
        "contacts between them by default). The nodal-volume term would read the volume of a "
        "tessellation, but that tessellation is made once at rest and cannot follow particles "
        "that pass the slot and change neighbours, so it is not used here. Particle contacts "
        "(Hertz, normal, between unbonded particles; last row) keep the compaction at "
        f"ρ/ρ₀ = {last_compaction(touch):.2f} (at the end) but jam the 5-diameter slot "
        f"after {int(touch.outflow_particles[-1])} particles (a cohesive granular arch): the "
        "same network then drains "
        f"{float(touch.flow_rate_volume) / float(d.flow_rate_volume):.2f}× as fast. Through "
        f"a 14 mm slot (7 diameters) {int(wide.outflow_particles[-1])} particles leave, "
        f"{outflow_in(wide, 0.0, 0.5)} of them in the first 0.5 s and "
        f"{outflow_in(wide, float(wide.time[-1]) - 0.5, float(wide.time[-1]))} in the last "
        "0.5 s: the flow slows instead of speeding up as it does without contacts.",
        "",
        "What μ′_sim = τ_walls/ε̇ measures here: the walls are Coulomb walls, so τ_walls is "
        "their friction times the lateral pressure, and the vertical force balance fixes it: "
        "τ_walls × perimeter × H = the walls' share of the weight (the two τ columns agree "
        f"within {max(bal, bal3):.0%} with friction; the walls carry {share:.0%} of the weight "
        "in the default window; without the term, which drains 7× faster, the balance does "
        f"not close, {f(force_balance_shear(n), 2)} against {f(n.wall_shear_stress_mean, 2)} "
        "Pa, likely the scaled inertia of the accelerating drop, S ρ_b U L/η ≈ 0.15 there "
        "(0.02 in the default), "
        "not separated). μ′_sim is that share over P H ε̇: the friction (and the "
        "lateral pressure the volumetric term makes, side/axial ≈ ν/(1 − ν)) and the cup's "
        "A/P set the numerator; the fluid's viscosity enters only through ε̇. The same fluid "
        f"(η₀ = 110, μ′(2πε̇) ≈ 110 Pa·s) gives μ′_sim = {f(free.viscosity_walls, 2)} Pa·s with "
        f"frictionless walls (τ ≈ 0: they push along their normals only, but at their "
        "lower edges), "
        f"{f(d.viscosity_walls, 3)} with friction 0.1 and {f(rough.viscosity_walls, 3)} with "
        "friction 0.3 (top-layer ε̇; "
        f"{float(d.viscosity_walls_volume) / float(d.viscosity_walls):.1f}× and "
        f"{float(rough.viscosity_walls_volume) / float(rough.viscosity_walls):.1f}× that with "
        "the volume ε̇): not a material "
        "property. That the source found 142.2 Pa·s near μ′(2πε̇) = 107.9 would need its "
        "friction, lateral pressure, cup shape and rate to combine that way; its set-up's "
        "friction and dimensions are not published, so it cannot be checked here.",
        "",
        "No exact prediction: drainage through a slot with Coulomb walls, a hanging drop and a "
        "compacting network has none. A size estimate for the frictionless case: the Stokes "
        "flux of an incompressible Newtonian fluid through a slit of width w in a thin wall, "
        "Q = π w² Δp/(32 η) per unit length (Hasimoto 1958), with the head Δp = ρ_b g H, "
        f"η = C55 η₀ the network's shear viscosity (C55 = {c55:.3f} per unit law modulus, the "
        "periodic bulk's static homogenisation; the term adds no shear) and ε̇ = Q/(W H₀), "
        f"gives {est:.3g} 1/s over the first 0.5 s, against {early_rate(free):.3g} 1/s "
        "measured there (the volume inside): the same order, the measurement "
        f"{early_rate(free) / est:.1f}× faster. Left out of the estimate: the compaction "
        "(which lets the column sink into the slot), the cup's finite width (W = 2w), the "
        "drop's pull, which grows as it fills (the frictionless run drains "
        f"{float(free.flow_rate_volume) / early_rate(free):.1f}× faster in the window than in "
        "the first 0.5 s), and the slot's 5 particles across.",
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
    page = ROOT / "results" / "process_outlet.md"
    # the kernel-stress section below its marker is benchmarks/gravity_outlet_kernel_report.py's
    from gravity_outlet_kernel_report import MARKER

    kept = page.read_text("utf-8").split(MARKER, 1) if page.exists() else [""]
    tail = ("\n" + MARKER + kept[1]) if len(kept) == 2 else ""
    page.write_text("\n".join(lines) + "\n" + tail, "utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
