"""Regenerate results/process.md and its PNGs: the process scenes (extrusion, gravity_flow)
at their defaults and at three resolutions, measured against the exact linear-viscoelastic
predictions and the source's heuristics.

    python benchmarks/process_report.py [--out DIR]   (repository root, venv active)

The flow out of a container (results/process_outlet.md, benchmarks/gravity_outlet_report.py)
is appended as it stands; its runs are not repeated here.

Runs in one process on Taichi's CPU arch, f64; prints the load average with the timings.
Run time: 567 s of scene runs on 2026-12-21, the shared 2-core CPU at load 2–3.4 (9 m 46 s in all;
the three volumetric-term extrusion rows about 170 s of it, the nodal term making a step about
5× dearer; 266 s before they and the wall-shear runs were added, at load 1.1–1.8).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
#: extrusion resolutions: layers n_z with h_mat = 7.5 mm, 6 mm wide (n_x = 0.8 n_z), 1 s hold
EXTRUSION_LAYERS = (5, 10, 15)
#: gravity-flow resolutions: layers with H₀ = 20 mm, 4 mm wide
COLUMN_LAYERS = (10, 20, 40)


def run_scene(name, overrides, out, page_only=False):
    """(record, wall time s) of the scene run into ``out`` (``page_only``: read it back when
    it is there)."""
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import RUNNERS

    scene = load_scene(name, overrides)
    path = Path(out) / f"{scene.name}.nc"
    if not (page_only and path.exists()):
        path = RUNNERS[scene.runner].run(scene, out, progress=False)
    ds = xr.open_dataset(path)
    return ds, float(ds.attrs["wall_time_s"])


def attr(ds, key):
    """A record attribute, JSON lists decoded."""
    value = ds.attrs[key]
    return json.loads(value) if isinstance(value, str) and value.startswith("[") else value


def extrusion_resolution(n_z):
    r = 7.5e-3 / (2 * n_z)
    n_x = max(1, round(6e-3 / (2 * r)))
    return [f"packing.cells=[{n_x},{n_x},{n_z}]", f"packing.radius={r!r}",
            "run.hold_time=1.0", "run.vtk=false"]


#: the extrusion's deviations by cause: (label, overrides), 0.5 s hold
RANDOM = ["packing.kind=random", "packing.box=[6e-3,6e-3,7.5e-3]", "packing.solid_fraction=0.55",
          "bonds.lambda=1.2"]
#: the nodal-volume term for ν = 0.45 (K = r |G*(2π v/h_mat)|); these rows stop at the end of
#: compression (the table reads t_c/5 and t_c only; the term makes a step 5× dearer)
NU45 = ["volumetric.kind=nodal", "volumetric.poisson_ratio=0.45", "run.hold_time=0.0"]
GEOMETRY_RUNS = (("cubic lattice, frictionless walls (the default)", []),
                 ("random packing (φ = 0.55, λ = 1.2), frictionless walls", RANDOM),
                 ("random packing, wall friction 0.3", RANDOM + ["run.wall_friction=0.3"]),
                 ("cubic lattice, nodal term ν = 0.45, frictionless walls", NU45),
                 ("random packing, nodal term ν = 0.45, frictionless walls", RANDOM + NU45),
                 ("random packing, nodal term ν = 0.45, wall friction 0.3",
                  RANDOM + NU45 + ["run.wall_friction=0.3"]))
#: the source's μ′_sim = τ_walls/ε̇: scenes/gravity_flow_friction.toml (random, friction 0.3)
FRICTION_RUNS = (("random packing, wall friction 0.3", []),
                 ("random packing, wall friction 0.3, nodal term ν = 0.45",
                  ["volumetric.kind=nodal", "volumetric.poisson_ratio=0.45"]))


def column_resolution(n_z):
    r = 20e-3 / (2 * n_z)
    n_x = max(1, round(4e-3 / (2 * r)))
    return [f"packing.cells=[{n_x},{n_x},{n_z}]", f"packing.radius={r!r}", "run.vtk=false"]


def plot_extrusion(ds, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    t = ds.time.values
    for ax, xs in ((a, t <= 0.06), (b, slice(None))):
        ax.plot(t[xs], ds.stress.values[xs], "o", ms=3, label="measured plate stress")
        ax.plot(t[xs], ds.stress_predicted.values[xs], "-", label="exact: M × Boltzmann(G_law)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("σ [Pa]")
    a.set_title("compression (0.05 s) and start of hold")
    b.set_title("compression and 6 s hold")
    a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_column(ds, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    t = ds.time.values
    ax.plot(t, 1e3 * ds.settlement.values, "o", ms=3, label="measured H₀ − H(t)")
    ax.plot(t, 1e3 * ds.settlement_predicted.values, "-", label="exact continuum ρgH₀²J(t)/(2M)")
    ax.plot(t, 1e3 * ds.settlement_predicted_layers.values, "--",
            label="exact, layered column × (N−1)/N")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("settlement [mm]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def f(x, digits=4):
    return f"{float(x):.{digits}g}"


def main():
    from tibpm.runtime import init_taichi

    parser = argparse.ArgumentParser()
    parser.add_argument("--out", default="/tmp/tibpm_process_report")
    parser.add_argument("--page-only", action="store_true",
                        help="rewrite the page from the records already in --out (runs only "
                             "the scenes whose record is missing)")
    args = parser.parse_args()
    po = args.page_only
    out = Path(args.out)
    init_taichi(arch="cpu", precision="f64")
    ex, ex_wall = run_scene("extrusion", [], out / "extrusion_default", po)
    col, col_wall = run_scene("gravity_flow", [], out / "gravity_default", po)
    load_default = os.getloadavg()
    plot_extrusion(ex, ROOT / "results" / "process_extrusion.png")
    plot_column(col, ROOT / "results" / "process_gravity_flow.png")
    ex_rows, col_rows = [], []
    for n in EXTRUSION_LAYERS:
        ds, wall = run_scene("extrusion", extrusion_resolution(n), out / f"extrusion_{n}", po)
        ex_rows.append((n, ds, wall))
    geo_rows = []
    for k, (label, overrides) in enumerate(GEOMETRY_RUNS):
        ds, wall = run_scene("extrusion", ["run.hold_time=0.5", "run.vtk=false"] + overrides,
                             out / f"extrusion_geometry_{k}", po)
        geo_rows.append((label, ds, wall))
    for n in COLUMN_LAYERS:
        if column_resolution(n)[:2] == ["packing.cells=[4,4,20]", "packing.radius=0.0005"]:
            col_rows.append((n, col, col_wall))   # the default run is this resolution
            continue
        ds, wall = run_scene("gravity_flow", column_resolution(n), out / f"gravity_{n}", po)
        col_rows.append((n, ds, wall))
    fric_rows = []
    for k, (label, overrides) in enumerate(FRICTION_RUNS):
        ds, wall = run_scene(str(ROOT / "scenes" / "gravity_flow_friction.toml"),
                             overrides + ["run.vtk=false"], out / f"gravity_friction_{k}", po)
        fric_rows.append((label, ds, wall))
    total = ex_wall + col_wall + sum(w for _, _, w in ex_rows + col_rows + geo_rows
                                     + fric_rows)
    loads = out / "loads.json"
    if not po or not loads.exists():
        loads.write_text(json.dumps({"default": load_default,
                                     "end": os.getloadavg()}))
    saved = json.loads(loads.read_text())
    load_default, load = saved["default"], saved["end"]
    lines = page(ex, ex_wall, col, col_wall, ex_rows, col_rows, load_default, load, total)
    lines[lines.index("## Gravity-driven flow (Maxwell fluid, η₀ = 110 Pa·s, H₀ = 20 mm, "
                      "frictionless walls)"):0] = geometry_table(geo_rows)
    lines += friction_table(fric_rows)
    lines += outlet_fragment()
    (ROOT / "results" / "process.md").write_text("\n".join(lines) + "\n", "utf-8")
    print("\n".join(lines))


def outlet_fragment() -> list[str]:
    """The flow out of the container, ``results/process_outlet.md`` as written by
    benchmarks/gravity_outlet_report.py (its runs are not repeated here), or nothing."""
    path = ROOT / "results" / "process_outlet.md"
    return ["", *path.read_text("utf-8").rstrip("\n").split("\n")] if path.exists() else []


def deviations(ds, at=(0.01, 0.05)):
    """σ/σ_exact − 1 of the plate stress at the instants ``at`` (s)."""
    t = ds.time.values
    return [float(ds.stress[i]) / float(ds.stress_predicted[i]) - 1
            for i in (int(np.argmin(abs(t - tt))) for tt in at)]


def term_share(ds, at=0.05) -> float:
    """The volumetric term's share K_c ε/σ_exact of the predicted plate stress at ``at`` (s)."""
    i = int(np.argmin(abs(ds.time.values - at)))
    return (float(ds.attrs.get("volumetric_confined_modulus_Pa", 0.0)) * float(ds.strain[i])
            / float(ds.stress_predicted[i]))


def periodic_oracle(overrides, bulk_ratio: float) -> dict:
    """The periodic bulk of the scene's packing with the nodal term at ``bulk_ratio``: its
    confined factor, the term's share of it per unit r, and Poisson's ratio, with and without."""
    from tibpm.mechanics.network_solver import bulk_factors, homogenise
    from tibpm.mechanics.linear_prediction import mode_factor
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import build as common

    system = common.periodic_bulk(load_scene("extrusion", overrides))
    m0 = mode_factor(homogenise(system), "uniaxial_strain")
    mr = mode_factor(homogenise(system, bulk_ratio=bulk_ratio, volumetric_weights="nodal"),
                     "uniaxial_strain")
    nu0 = bulk_factors(system).poisson_ratio
    nur = bulk_factors(system, bulk_ratio=bulk_ratio, volumetric_weights="nodal").poisson_ratio
    return {"M0": m0, "Mr": mr, "share": (mr - m0) / bulk_ratio, "nu0": nu0, "nur": nur}


def geometry_table(rows) -> list[str]:
    """The extrusion's deviation from the exact prediction by cause: packing, friction, strain,
    compressibility (the volumetric term)."""
    out = ["Deviations by cause (0.5 s hold, or none with the term; σ/σ_exact − 1 of the plate "
           "stress at 1.8 % and at 8.9 % strain, i.e. at t_c/5 and t_c; M: the packing's "
           "uniaxial-strain factor from the periodic bulk, + K_c/|G*| with the term, K_c its "
           "confined share and |G*| = |G*_law(2π v/h_mat)| the modulus its ν = 0.45 is taken "
           "against; side/plate: the side walls' |F_x| + |F_y| over the plate force at t_c):",
           "",
           "| set-up | particles | M | deviation at 1.8 % | at 8.9 % | side/plate | "
           "wall time [s] |", "|---|---|---|---|---|---|---|"]
    for label, ds, wall in rows:
        dev = deviations(ds)
        i = int(np.argmin(abs(ds.time.values - 0.05)))
        side = float(ds.side_wall_force[i]) / float(ds.plate_force[i])
        m = f"{ds.attrs['uniaxial_strain_factor']:.4f}"
        if "volumetric_confined_modulus_Pa" in ds.attrs:
            m += (f" + {float(ds.attrs['volumetric_confined_modulus_Pa']) / float(ds.attrs['volumetric_reference_modulus']):.3f}")
        out.append(f"| {label} | {ds.attrs['particles']} | {m} | {dev[0]:+.2%} | "
                   f"{dev[1]:+.2%} | {side:.3f} | {wall:.1f} |")
    out += ["", "Geometry: the random packing in the cup is stiffer than the periodic bulk "
            "that M comes from, by 5 % at small strain: the same sign as the random slab's β "
            "excess over the bulk factor in `results/bulk_factors.md` (the layers next to the "
            "walls; why they are stiffer was not analysed there or here). Large strain: the "
            "excess grows by 2 points from 1.8 % to 8.9 % strain on the random packing and not "
            "on the cubic one, whose chains of bonds are exactly linear in axial compression; "
            "that the random network's bond turning is the cause is likely but was not "
            "separated. Friction: the random packing presses on the side walls (its Poisson "
            "ratio is not 0: side/plate ≈ 0.3), so with friction 0.3 the side walls resist "
            "the compaction by shear and the plate needs 7 % more force, which the "
            "uniaxial-strain prediction leaves out; on the cubic lattice (ν = 0) friction "
            "would change nothing.", ""]
    return out + compressibility_text(rows)


def compressibility_text(rows) -> list[str]:
    """The paragraph on compressibility, with and without the volumetric term, from the
    deviation rows (their order: GEOMETRY_RUNS)."""
    by = {label: ds for label, ds, _ in rows}
    cub, rnd, rnd_f, cub_k, rnd_k, rnd_kf = (by[label] for label, _ in GEOMETRY_RUNS)
    r_cub, r_rnd = float(cub_k.attrs["bulk_ratio"]), float(rnd_k.attrs["bulk_ratio"])
    o_cub, o_rnd = periodic_oracle([], r_cub), periodic_oracle(RANDOM, r_rnd)
    nu = 0.45
    m_over_e = (1 - nu) / ((1 + nu) * (1 - 2 * nu))
    i = int(np.argmin(abs(cub_k.time.values - 0.01)))
    dev_cub_sample = float(cub_k.stress[i]) / float(cub_k.stress_predicted_sample[i]) - 1
    strain_ratio = float(cub_k.sample_strain[i]) / float(cub_k.strain[i])
    w_b = 1 - term_share(rnd_k)
    dev_b, dev_tot = deviations(rnd)[1], deviations(rnd_k)[1]
    dev_term = (dev_tot - w_b * dev_b) / (1 - w_b)
    w_c = 1 - term_share(cub_k)
    dev_term_cub = (deviations(cub_k)[1] - w_c * deviations(cub)[1]) / (1 - w_c)
    hull = (float(rnd_k.attrs["volumetric_confined_modulus_Pa"])
            / float(rnd_k.attrs["volumetric_bulk_modulus"]))
    hull_cub = (float(cub_k.attrs["volumetric_confined_modulus_Pa"])
                / float(cub_k.attrs["volumetric_bulk_modulus"]))
    return [
        "Compressibility: a pair-bond network has ν ≤ 1/4 (periodic bulk: the cubic lattice "
        f"ν = {o_cub['nu0']:.3f}, the random packing ν = {o_rnd['nu0']:.3f}), so its confined "
        "modulus M stays within a factor 1.2 of its Young's modulus, where a nearly "
        f"incompressible material has M ≫ E (isotropic, ν = 0.45: M = {m_over_e:.2f} E). The "
        "last three rows add the nodal-volume term (`[volumetric] kind = \"nodal\"`, "
        "`poisson_ratio = 0.45`): nodal, not the bonds kind, because the bonds' dilatation "
        "relaxes away by non-affine motion on a random packing and stalls near ν = 0.45 "
        "(`results/volumetric.md`), while the tessellation's volume cannot be relaxed away; the "
        f"periodic bulk with it has ν = {o_cub['nur']:.3f} (cubic, K = {r_cub:.3f} |G*|) and "
        f"{o_rnd['nur']:.3f} (random, K = {r_rnd:.3f} |G*|). The prediction adds the term's "
        "confined share K_c ε (the term is elastic): K_c = K × V_tess/(H_bond A) under the "
        "affine uniaxial strain, the hull of the centres over the cup, "
        f"{hull_cub:.4f} K on the 8 × 8 lattice and {hull:.4f} K on the random packing (its "
        "outer half-particle shell has no tessellation). In the periodic bulk the term adds "
        f"{o_rnd['share']:.4f} r to the random packing's confined factor (affine: r), so "
        "non-affine relaxation does not lower it there. On the cubic lattice, where that "
        "prediction is exact, the plate stress is "
        f"{deviations(cub_k)[0]:+.2%} / {deviations(cub_k)[1]:+.2%} off: the walls' Hertz "
        "compliance (E = 1e8 Pa). Axially the plate and bottom contacts take part of the "
        f"travel (the measured layer strain is {strain_ratio:.4f} × the nominal at 1.8 %; "
        f"against that strain the deviation is {dev_cub_sample:+.2%}), and laterally the "
        "term pushes the sample onto the side walls (side/plate ≈ 3, against 0 without it), "
        "whose overlap lets it widen and so relieves the term; with stiffer walls the deviation "
        "falls as E^(−2/3) (the test cup with K = 1e5 Pa: −3.7 % at 1e9 Pa, −0.8 % at 1e10 Pa; "
        "`tests/scenes/test_process_scenes.py::test_extrusion_with_volumetric_term_follows_the_exact_"
        "prediction` runs at 1e10 Pa). On the random packing the term carries "
        f"{1 - w_b:.0%} of the predicted stress at t_c; if the bonds' share kept its "
        f"{dev_b:+.1%} (the row without the term), the term's share would be {dev_term:+.1%} "
        "off, the same sign as on the cubic lattice, where the same split gives "
        f"{dev_term_cub:+.1%} (the wall compliance alone), and about twice its size; what "
        "the rest is (the random surface against the walls, the affine estimate of K_c in "
        "the cup) was not separated. With friction 0.3 and the term the plate needs "
        f"{(1 + deviations(rnd_kf)[1]) / (1 + dev_tot) - 1:.0%} more force than without "
        "friction (without the term: "
        f"{(1 + deviations(rnd_f)[1]) / (1 + dev_b) - 1:.0%}): the term's lateral push "
        "(side/plate ≈ 3) gives the side walls ten times the normal force to shear with, the "
        "Janssen effect of a nearly incompressible material in a rough cup, which the "
        "uniaxial-strain prediction leaves out.", ""]


def friction_table(rows) -> list[str]:
    """The source's μ′_sim = τ_walls/ε̇ beside μ′(2π ε̇), η₀ and the estimate μ_f K₀ η_ax M."""
    from tibpm.mechanics.network_solver import homogenise
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import build as common

    out = ["", "Wall shear (the source's μ′_sim = τ_walls/ε̇; `scenes/gravity_flow_friction.toml`: "
           "the same fluid as a random packing, φ = 0.55, λ = 1.2, H₀ = 20 mm, 4 mm wide, "
           "walls with friction 0.3; window [0.25, 0.5] s; K₀ = C13/C33 the periodic bulk's "
           "lateral-stress ratio in uniaxial strain; u/u_exact: the settlement at the end over "
           "the frictionless prediction):", "",
           "| set-up | particles | ε̇ [1/s] | τ_walls [Pa] | μ′_sim [Pa·s] | μ′(2πε̇) [Pa·s] | "
           "η₀ [Pa·s] | K₀ | μ_f K₀ η_ax M [Pa·s] | u/u_exact | wall time [s] |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    scene = load_scene(str(ROOT / "scenes" / "gravity_flow_friction.toml"))
    system = common.periodic_bulk(scene)
    for label, ds, wall in rows:
        c = homogenise(system, bulk_ratio=float(ds.attrs.get("bulk_ratio", 0.0)),
                       volumetric_weights="nodal")
        k0 = float(np.mean([c[0, 2], c[1, 2]]) / c[2, 2])
        est = (scene["run"]["wall_friction"] * k0 * float(ds.viscosity_axial)
               * float(ds.attrs["uniaxial_strain_factor"]))
        ratio = float(ds.settlement[-1]) / float(ds.settlement_predicted[-1])
        # the estimate presumes steady creep, which a column with an elastic term has not
        est_text = "— (no steady creep)" if "bulk_ratio" in ds.attrs else f(est)
        out.append(f"| {label} | {ds.attrs['particles']} | {f(ds.flow_rate)} | "
                   f"{f(ds.wall_shear_stress_mean)} | {f(ds.viscosity_walls)} | "
                   f"{f(ds.heuristic_viscosity)} | {f(ds.zero_shear_viscosity)} | {k0:.3f} | "
                   f"{est_text} | {ratio:.3f} | {wall:.1f} |")
        if "bulk_ratio" not in ds.attrs:
            k0_bonds, est_bonds = k0, est
    no_term, term = rows[0][1], rows[1][1]
    out += ["", "There is no exact prediction with wall shear: the walls carry part of the "
            "weight, so the column's stress falls off from the uniform uniaxial state with "
            "height and depth (Janssen), and each depth creeps at its own rate. What μ′_sim "
            "measures: τ_walls = μ_f × the lateral stress, K₀ × the mean axial stress ρgH₀/2 in "
            "uniaxial strain, and ε̇ = ρgH₀/(2 η_ax M) in steady creep, so τ_walls/ε̇ ≈ μ_f K₀ "
            "η_ax M: the wall friction times the packing's lateral-stress ratio times the axial "
            "viscosity, not a shear viscosity. Without the term K₀ is small (a pair-bond "
            f"network: K₀ = {k0_bonds:.3f}) and μ′_sim = {f(no_term.viscosity_walls)} Pa·s, "
            f"far below μ′(2πε̇) = {f(no_term.heuristic_viscosity)} and η₀ = 110 Pa·s; the "
            f"estimate gives its size ({f(est_bonds)} Pa·s, "
            f"{float(no_term.viscosity_walls) / est_bonds - 1:+.0%} off; the estimate takes "
            "the uniform uniaxial state that the wall shear disturbs, not separated further). "
            "By this estimate the source's 142.2 Pa·s (against μ′ = 107.9) would need "
            "μ_f K₀ M ≈ 142.2/η_ax ≈ 1.3 (η_ax ≈ η₀): a friction, lateral-stress ratio and "
            "confined factor the seed does not state; in this model μ′_sim is set by them, not "
            "by the material's shear viscosity, and why it came out near μ′ there cannot be "
            "checked here. "
            "With the term (ν = 0.45, K₀ near ν/(1 − ν) = 0.82) the closed cup cannot flow at "
            "all: the only motion left is compaction, which the term resists elastically, so "
            f"the column creeps to rest (ε̇ = {f(term.flow_rate)} 1/s in the window) and "
            f"τ_walls/ε̇ = {f(term.viscosity_walls)} Pa·s is a ratio of a static wall stress "
            "to a vanishing rate, not a viscosity; friction then holds "
            f"{1 - float(term.settlement[-1]) / float(term.settlement_predicted[-1]):.0%} of "
            "the frictionless settlement back. A flow the source's way (material leaving "
            "the container, at constant volume) needs an outlet, which this column has not: "
            "the next subsection gives it one."]
    return out


def page(ex, ex_wall, col, col_wall, ex_rows, col_rows, load_default, load, total):
    m = ex.attrs["uniaxial_strain_factor"]
    dev_c = float(ex.compression_viscosity) / float(ex.compression_viscosity_exact) - 1
    dev_r = float(ex.relaxation_viscosity) / float(ex.relaxation_viscosity_exact) - 1
    late = ex.time.values >= 0.05 / 4
    dev_max = np.abs(ex.stress.values[late] / ex.stress_predicted.values[late] - 1).max()
    n_col = round(col.attrs["initial_height_m"] / (2 * float(col.radius[0])))
    lines = [
        "# Process scenes: extrusion and gravity-driven flow against exact predictions",
        "",
        "Regenerate: `python benchmarks/process_report.py` (repository root, venv active; writes "
        "this file, `results/process_extrusion.png`, `results/process_gravity_flow.png`; "
        f"{total:.0f} s of scene runs here, load average {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} at "
        "the end, 2-core CPU shared with other runs, Taichi CPU f64).",
        "",
        "The exact prediction is Boltzmann superposition of the bond law's relaxation modulus "
        "times the network's factor for the mode the geometry imposes "
        "(`tibpm.mechanics.linear_prediction`). Both scenes are closed cups with frictionless "
        "walls, so every material point is in uniaxial strain and the factor is the confined "
        f"modulus M = C33 per unit law modulus (cubic lattice, area-matched bonds: M = {m:g}; "
        "`results/bulk_factors.md`). Shear (C44) would be the factor of a rheometer gap or a "
        "wall-sheared flow, Young's E = 1/S33 of a sample with free lateral faces, 3 × the "
        "shear factor (Trouton) an incompressible fluid's extension.",
        "",
        "## Extrusion (material 1, h_mat = 7.5 mm, v_plate = 0.012 m/s, 0.05 s compression, "
        "6 s hold)",
        "",
        f"Default run: {ex.attrs['particles']} particles, {ex.attrs['bonds']} bonds, "
        f"{sum(attr(ex, 'steps'))} steps, {ex_wall:.1f} s wall time (load average "
        f"{load_default[0]:.2f}). Masses at the real density during compression, × "
        f"{attr(ex, 'mass_scaling')[1]:g} during the hold (ω₁ ≈ "
        f"{attr(ex, 'lowest_eigenfrequency_rad_s')[0]:.0f} and "
        f"{attr(ex, 'lowest_eigenfrequency_rad_s')[1]:.0f} rad/s).",
        "",
        "| quantity | measured | exact prediction | source's estimate | measured/exact − 1 |",
        "|---|---|---|---|---|",
        f"| compression-phase viscosity σ(t_c)/(ε̇ M) [Pa·s] | {f(ex.compression_viscosity)} | "
        f"{f(ex.compression_viscosity_exact)} | μ′(2π v/h_mat) = "
        f"{f(ex.heuristic_compression_viscosity)} (seed: 399) | {dev_c:+.2%} |",
        f"| relaxation-phase viscosity ∫(σ − σ_end)dt/(ε M) over the hold [Pa·s] | "
        f"{f(ex.relaxation_viscosity)} | {f(ex.relaxation_viscosity_exact)} (endless hold: "
        f"{f(ex.relaxation_viscosity_limit)}) | η₀ = Σμ = {f(ex.heuristic_relaxation_viscosity)}"
        f" (seed: 4256) | {dev_r:+.2%} |",
        "",
        f"The plate stress follows the exact prediction within {dev_max:.2%} from t_c/4 to the "
        "end of the hold (figure). The rest is contact compliance: the Hertz walls (E = 1e8 Pa) "
        "take part of the plate's travel, so the bonds' strain is "
        f"{float(ex.sample_strain[-1] / ex.strain[-1]):.4f} × the nominal one; the prediction "
        "of the measured layer strain (`stress_predicted_sample`) matches to 1e-5. The lattice "
        "is exactly linear in axial compression (each column is a chain of bonds), so the "
        "8.9 % strain adds no geometric nonlinearity.",
        "",
        "Why the source's estimates differ: μ′(ω = 2π ε̇) is the steady oscillatory viscosity at "
        "one frequency; the plate's σ/ε̇ after a ramp from rest is the start-up viscosity "
        "∫₀^t_c G(s) ds, which with material 1's spring k_e = 7423 Pa grows as k_e t_c "
        "(371 Pa·s of the exact value here) and holds the fast arms' whole Σμ_i(1 − e^{−t/τ_i}). "
        "η₀ = Σμ is the relaxation integral only after an instantaneous strain step: a ramp of "
        "t_c = 0.05 s lets the arms with τ = 7.8 ms and 16 µs relax during it and part of the "
        "τ = 92 ms arm, giving the endless-hold value above; a 6 s hold (5 τ₁) leaves the "
        "slowest arm's tail and σ_end − k_e ε uncaptured, giving the finite-hold value. "
        "Measured and exact are compared through the same integral.",
        "",
        "Inertia: the plate starts at full speed, a step in velocity that sends a compression "
        "wave of stress amplitude about ρ c v_plate (c = √(M|G*|/ρ)) through the sample. "
        "Material 1's fast arm (3.98 MPa, τ = 16 µs) damps it within a few steps, so the "
        "default is quasi-static at the real density. A law without such an arm rings: the "
        "seed's Burgers set for 11.5–34.1 rad/s on the test's 2 × 2 × 6 cup deviates by up to "
        "30 % at 1000 kg/m³, 2.6 % at 10 kg/m³ and under 2 % at 1 kg/m³ "
        "(`tests/scenes/test_process_scenes.py::test_extrusion_takes_a_burgers_law_file`); mass "
        "scaling would make this worse, which is why the compression runs unscaled.",
        "",
        "Resolution (h_mat = 7.5 mm, 6 mm wide, 1 s hold; compression viscosity and the plate "
        "stress at the end of compression):",
        "",
        "| layers | particles | bonds | steps | wall time [s] | σ(t_c) [Pa] | exact [Pa] | "
        "deviation | compression viscosity [Pa·s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n, ds, wall in ex_rows:
        i = int(np.argmin(abs(ds.time.values - 0.05)))
        s, p = float(ds.stress[i]), float(ds.stress_predicted[i])
        lines.append(f"| {n} | {ds.attrs['particles']} | {ds.attrs['bonds']} | "
                     f"{sum(attr(ds, 'steps'))} | {wall:.1f} | {s:.2f} | {p:.2f} | "
                     f"{s / p - 1:+.3%} | {f(ds.compression_viscosity)} |")
    lines += [
        "",
        "On the cubic lattice the prediction itself does not depend on the resolution (M = 1 "
        "for every N); the deviation is the Hertz overlap at the plate and the bottom, which "
        "grows with the particle radius at a given stress (δ ∝ (σ/E)^(2/3) r) and so falls as "
        "1/N against the fixed height.",
        "",
        "## Gravity-driven flow (Maxwell fluid, η₀ = 110 Pa·s, H₀ = 20 mm, frictionless walls)",
        "",
        f"Default run: {col.attrs['particles']} particles, {col.attrs['bonds']} bonds, "
        f"{col.attrs['steps']} steps, {col_wall:.1f} s wall time. Parameters: k = [2000, 20000] "
        "Pa, μ = [80, 30] Pa·s, k_e = 0 (a fluid: no equilibrium spring), μ′(1 rad/s) = 110, "
        "μ′(10 rad/s) = 99 Pa·s; the source's material 2 has no published parameters.",
        "",
        "| quantity | measured | exact prediction | source's estimate |",
        "|---|---|---|---|",
        f"| flow rate ε̇ = ΔH/(H₀Δt) over the second half [1/s] | {f(col.flow_rate)} | "
        f"{f(col.flow_rate_exact)} (layered: {f(float(col.flow_rate_exact) * (n_col - 1) / n_col)}) | |",
        f"| axial viscosity ρgH₀/(2ε̇M) [Pa·s] | {f(col.viscosity_axial)} | "
        f"{f(col.viscosity_axial_exact)} | μ′(2πε̇) = {f(col.heuristic_viscosity)}; "
        f"η₀ = {f(col.zero_shear_viscosity)} |",
        f"| wall viscosity τ_walls/ε̇ (the source's μ′_sim) [Pa·s] | {f(col.viscosity_walls)} | "
        "— | seed: 142.2 against 107.9 |",
        "",
        "The measured settlement follows the layered exact creep (ρgH₀²/2 · J(t)/M × (N − 1)/N) "
        "after the first 20 ms (figure); the continuum prediction lies 1/N above: a "
        "column of N bond layers carries, in its lowest bond, the weight of N − 1 layers, not "
        "N, so the measured axial viscosity is η₀ N/(N − 1) in steady creep. The creep's "
        "retardation transient is over by 0.1 s (J(t) has slope 1/η₀ to 5e-4 there), so the "
        "window [0.25, 0.5] s measures steady flow; the compaction (about 12 % strain by the "
        "end) changes nothing in a chain of linear bonds, each of which carries the same weight "
        "however short it gets. μ′(2πε̇) is close to η₀ because 2πε̇ ≈ 3 rad/s is below "
        "1/τ of both arms: the heuristic and the exact value agree here for that reason only, "
        "and would part at a faster flow. "
        "τ_walls is zero: the cubic lattice's Poisson ratio is 0, so the column "
        "presses nothing on the side walls, and frictionless walls take no shear anyway. The "
        "source's μ′_sim = τ_walls/ε̇ needs friction and a lateral pressure: a random packing "
        "(ν ≈ 0.06–0.19, `results/bulk_factors.md`) with `run.wall_friction` > 0 gives it, "
        "with no exact prediction (the wall shear makes the column's state non-uniform; the "
        "wall-shear table below). Compressibility: a pair-bond network compacts under its own "
        "weight (the column shortens with no lateral flow), which an incompressible fluid "
        "cannot; with an elastic volumetric term K the column creeps to a bound instead of "
        "flowing (exact: ρgH₀²/2 × J(t) of M G_law(t) + K_c, within 0.3 % on the test column, "
        "`tests/scenes/test_process_scenes.py::test_fluid_column_with_elastic_bulk_term_creeps_to_a_"
        "bound`), and in the rough cup below.",
        "",
        "Resolution (H₀ = 20 mm, 4 mm wide):",
        "",
        "| layers | particles | steps | wall time [s] | ε̇ [1/s] | exact continuum | "
        "measured/exact − 1 | (N − 1)/N − 1 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n, ds, wall in col_rows:
        dev = float(ds.flow_rate) / float(ds.flow_rate_exact) - 1
        lines.append(f"| {n} | {ds.attrs['particles']} | {ds.attrs['steps']} | {wall:.1f} | "
                     f"{f(ds.flow_rate)} | {f(ds.flow_rate_exact)} | {dev:+.3%} | "
                     f"{-1 / n:+.3%} |")
    worst = max(abs(float(ds.flow_rate) / float(ds.flow_rate_exact) - (n - 1) / n)
                for n, ds, _ in col_rows)
    lines += ["", "The flow rate converges to the continuum prediction as 1/N, the layered "
              "lattice's first-order error; beyond it (the bottom wall's contact compliance, "
              f"the transient, inertia) at most {worst:.1e} of the rate remains."]
    return lines


if __name__ == "__main__":
    main()
