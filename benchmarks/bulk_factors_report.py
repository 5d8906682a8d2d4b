"""Bulk micro–macro factors of bonded packings (static homogenisation) and the rheometer slab's β
converging to them with height.

    python benchmarks/bulk_factors_report.py            # writes results/bulk_factors.{md,png}
    python benchmarks/bulk_factors_report.py --quick    # smaller random samples (a check)

The tables are the linear bond-network oracle of ``tibpm.mechanics.network_solver`` (numpy/scipy,
no Taichi): the packings and bonds are those the scenes build (``tibpm.sample.packing``,
``tibpm.sample.system.build_system``), the bonds linearised as the engine moves them. Bulk: a fully
periodic packing under each unit macroscopic strain, the particle displacements and rotations
relaxed; slab: the rheometer's slab (periodic laterally, plate layers prescribed with their
rotations held) under a unit plate displacement. Beside the oracle: the Taichi engine's
deforming periodic cell (scene ``periodic_cell``, static mode) on the same packings.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "python benchmarks/bulk_factors_report.py"
RADIUS = 0.5e-3                                    # m
CUBIC_PHI = np.pi / 6


def periodic_system(kind, n, alpha_unused=None, phi=CUBIC_PHI, lam=1.05, seed=0):
    from tibpm.sample.packing import cubic_lattice, fcc_lattice, random_packing
    from tibpm.sample.system import build_system

    per = (True, True, True)
    if kind == "cubic":
        x, r, box = cubic_lattice([n] * 3, RADIUS)
    elif kind == "fcc":
        x, r, box = fcc_lattice([n] * 3, RADIUS)
    else:
        edge = n * 2 * RADIUS * (CUBIC_PHI / phi) ** (1 / 3)   # about n³ particles
        x, r, box = random_packing([edge] * 3, phi, RADIUS, 0.0, seed, per)
    return build_system(x, r, 1000.0, lam, box, per)


def random_slab(layers, lateral, phi, lam, seed):
    """The rheometer scene's random slab: plates = particles within one diameter of the bottom
    and top (tibpm.scenes.oscillatory_shear.build_slab), periodic in x, y."""
    from tibpm.scenes.loader import validate_scene
    from tibpm.scenes import build as common
    from tibpm.scenes import oscillatory_shear as osc

    d = 2 * RADIUS
    edge = (CUBIC_PHI / phi) ** (1 / 3) * d
    data = common.packaged_defaults(osc.NAME)
    data["packing"] = {"kind": "random", "box": [lateral * edge, lateral * edge, layers * edge],
                       "solid_fraction": phi, "radius": RADIUS, "seed": seed}
    data["bonds"]["lambda"] = lam
    return osc.build_slab(validate_scene({"scene": osc.NAME, **data}))


def slab_beta(system, h, area, axis, alpha):
    from tibpm.mechanics.network_solver import slab_response

    return slab_response(system, 1, 2, axis, h, area, alpha=alpha).modulus


def bulk_rows(random_n, seeds, log):
    from tibpm.mechanics.network_solver import bulk_factors
    from tibpm.mechanics.micro_macro import cubic_bulk_factors

    rows = []
    for kind, n, phi, lam in (("cubic", 4, CUBIC_PHI, 1.05), ("fcc", 3, 0.74, 1.05),
                              ("random", random_n, CUBIC_PHI, 1.2),
                              ("random", random_n, 0.6, 1.05), ("random", random_n, 0.6, 1.2)):
        for alpha in (1.0, 0.3, 0.0):
            if kind == "random" and alpha == 0.0:
                continue                 # central forces only: random packings are floppy
            vals, t0 = [], time.perf_counter()
            for seed in (seeds if kind == "random" else [0]):
                s = periodic_system(kind, n, phi=phi, lam=lam, seed=seed)
                b = bulk_factors(s, alpha)
                vals.append((s.n_particles, b.coordination, b.shear_factor,
                             b.isotropic_shear_factor, b.bulk_factor, b.uniaxial_strain_factor,
                             b.poisson_ratio))
            v = np.array(vals)
            closed = cubic_bulk_factors(alpha) if kind == "cubic" else None
            rows.append((kind, phi, lam, alpha, len(vals), v.mean(0),
                         v.std(0, ddof=1) if len(vals) > 1 else None, closed))
            log(f"bulk {kind} φ={phi:.3f} λ={lam} α={alpha}: {v.mean(0).round(4)} "
                f"({time.perf_counter() - t0:.1f} s)")
    return rows


CELL_CASES = (("cubic", 4, CUBIC_PHI, 1.05, 1.0), ("cubic", 4, CUBIC_PHI, 1.05, 0.3),
              ("fcc", 3, 0.74, 1.05, 1.0), ("fcc", 3, 0.74, 1.05, 0.3),
              ("random", None, CUBIC_PHI, 1.2, 1.0), ("random", None, CUBIC_PHI, 1.2, 0.3))
CELL_FACTORS = ("shear_factor", "bulk_factor", "uniaxial_strain_factor", "poisson_ratio")


def cell_rows(random_n, log):
    """The deforming periodic cell (scene periodic_cell, static mode, seed 0) beside the
    static oracle of the same packing: (kind, φ, λ, α, particles, coordination, record)."""
    import tempfile

    import xarray as xr

    from tibpm.runtime import init_taichi
    from tibpm.scenes.loader import validate_scene
    from tibpm.scenes import build as common
    from tibpm.scenes import periodic_cell as pc

    init_taichi(arch="cpu", precision="f64")
    rows = []
    for kind, n, phi, lam, alpha in CELL_CASES:
        t0 = time.perf_counter()
        data = common.packaged_defaults(pc.NAME)
        if kind == "random":
            edge = random_n * 2 * RADIUS * (CUBIC_PHI / phi) ** (1 / 3)
            data["packing"] = {"kind": "random", "box": [edge] * 3, "solid_fraction": phi,
                               "radius": RADIUS, "seed": 0}
        else:
            data["packing"] = {"kind": kind, "cells": [n] * 3, "radius": RADIUS}
        data["bonds"].update({"lambda": lam, "alpha": alpha})
        scene = validate_scene({"scene": pc.NAME, **data})
        with tempfile.TemporaryDirectory() as tmp:
            with xr.open_dataset(pc.run(scene, tmp, progress=False)) as ds:
                ds = ds.load()
        rows.append((kind, phi, lam, alpha, int(ds.attrs["particles"]),
                     float(ds.coordination_number), ds))
        log(f"cell {kind} α={alpha}: " + ", ".join(f"{k} {float(ds[k]):.5f}/"
                                                  f"{float(ds[k + '_oracle']):.5f}"
                                                  for k in CELL_FACTORS)
            + f" ({time.perf_counter() - t0:.1f} s)")
    return rows


def cubic_slab_rows(layers, alpha=1.0):
    from tibpm.mechanics.micro_macro import cubic_bulk_factors, cubic_slab_beta
    from tibpm.sample.packing import cubic_lattice
    from tibpm.sample.system import build_system

    bulk = cubic_bulk_factors(alpha)["shear_factor"]
    rows = []
    for n in layers:
        x, r, box = cubic_lattice([3, 3, n], RADIUS)
        z = x[:, 2]
        group = np.where(z == z.min(), 1, np.where(z == z.max(), 2, 0))
        s = build_system(x, r, 1000.0, 1.05, box, (True, True, False), group)
        h, area = float(z.max() - z.min()), float(np.prod(s.box_size[:2]))
        rows.append((n, float(cubic_slab_beta(n, alpha)), slab_beta(s, h, area, 0, alpha),
                     bulk))
    return rows


def random_slab_rows(heights, lateral, phi, lam, seeds, alpha, bulk, log):
    rows = []
    for n in heights:
        betas, t0 = [], time.perf_counter()
        for seed in seeds:
            s, h, area = random_slab(n, lateral, phi, lam, seed)
            betas.append((slab_beta(s, h, area, 0, alpha), slab_beta(s, h, area, 2, alpha),
                          h))
        b = np.array(betas)
        rows.append((n, b[:, 2].mean(), b[:, 0].mean(), b[:, 0].std(ddof=1) if len(b) > 1
                     else 0.0, b[:, 1].mean(), *bulk))
        log(f"random slab {n} layers: shear β {b[:, 0].mean():.4f}, compression "
            f"{b[:, 1].mean():.4f} ({time.perf_counter() - t0:.1f} s)")
    return rows


def fit_rate(n, excess):
    """p of excess ∝ n^−p (least squares in log–log)."""
    ok = np.asarray(excess) > 0
    return float(-np.polyfit(np.log(np.asarray(n, float)[ok]), np.log(np.asarray(excess)[ok]),
                             1)[0])


def write(out, bulk, cubic, rand, rand_cfg, quick, wall, cells):
    from tibpm.mechanics.micro_macro import slab_calibration_error

    fmt = lambda m, s, k: f"{m[k]:.4f}" + (f" ± {s[k]:.4f}" if s is not None else "")
    lines = ["# Bulk micro–macro factors and the slab's β", "",
             f"Regenerate: `{COMMAND}{' --quick' if quick else ''}` (repository root, venv "
             f"active; writes this file and `results/bulk_factors.png`; {wall:.0f} s here).", "",
             "Per unit bond-law modulus k (area-matched bonds, πR_b² = L²; normal kA/L, "
             "tangential αkA/L, no bending/twisting moments), from the linear bond-network "
             "oracle `tibpm.mechanics.network_solver` (static homogenisation of a fully periodic "
             "packing: the particle displacements and rotations relaxed under each unit "
             "strain). Shear factor: C44 (mean of C44, C55, C66), simple shear along the box "
             "axes as the rheometer shears; isotropic shear: the Voigt-type projection "
             "(C11+C22+C33−C12−C13−C23+3(C44+C55+C66))/15; bulk factor K = ΣC_ab/9 over the "
             "normal block; uniaxial-strain factor M = C11 (mean); Poisson ratio C12/(C11+C12) "
             "(uniaxial stress along a box axis). Random packings: mean ± standard deviation "
             "over the seeds (n = column).", "",
             "| packing | φ | λ | α | seeds | particles | coordination | shear C44 | "
             "isotropic shear | bulk K | uniaxial strain M | Poisson ν | closed form (cubic) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind, phi, lam, alpha, n_seeds, m, s, closed in bulk:
        cf = ""
        if closed:
            cf = (f"C44 = α/2 = {closed['shear_factor']:g}, M = 1, K = 1/3, ν = 0; "
                  f"max deviation {max(abs(m[2] - closed['shear_factor']), abs(m[5] - 1), abs(m[4] - 1 / 3), abs(m[6])):.1e}")
        lines.append(f"| {kind} | {phi:.3f} | {lam:g} | {alpha:g} | {n_seeds} | {m[0]:.0f} | "
                     f"{fmt(m, s, 1)} | {fmt(m, s, 2)} | {fmt(m, s, 3)} | {fmt(m, s, 4)} | "
                     f"{fmt(m, s, 5)} | {fmt(m, s, 6)} | {cf} |")
    rnd = [r for r in bulk if r[0] == "random"]
    nu_max = max(r[5][6] for r in rnd)
    lines += ["", f"The cubic lattice gives its closed form to round-off; fcc with α = 0 (central "
              "forces) obeys the Cauchy relation C12 = C44, ν = 1/3; with α = 1 every bond is "
              "an isotropic spring and fcc's response is affine (ν = 0). The random packings' "
              f"Poisson ratio stays below 0.25 (largest here {nu_max:.3f}), the pair-bond cap "
              "of physics.md.", ""]
    # ---- the dynamic cell
    lines += ["## The deforming periodic cell beside the oracle", "",
              "Scene `periodic_cell` (static mode, `tibpm.engine.cell.DeformingCell`): the "
              "Taichi engine's bonds in a fully periodic cell H = (I + E(t))H0 under ε₀ sin ωt "
              "(ε₀ = 1e-4, elastic bond, masses scaled so that the cell's lowest eigenfrequency "
              "is 30 ω, 2 periods fitted), stress by the bond virial; simple shear xy gives "
              "C66, volumetric strain K, uniaxial strain zz C33 and ν = C13/(C13 + C33). Each "
              "cell: the dynamic value / the static oracle of the same packing (its C66, "
              "ΣC_ab/9, C33, C13/(C13 + C33); one seed, so the random rows differ from the "
              "seed means above by the seed scatter).", "",
              "| packing | φ | λ | α | particles | coordination | shear C66 | bulk K | "
              "uniaxial strain C33 | Poisson ν | largest relative deviation |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    worst = 0.0
    for kind, phi, lam, alpha, n_p, coord, ds in cells:
        dev = max(abs(float(ds[k]) / float(ds[k + "_oracle"]) - 1)
                  for k in CELL_FACTORS[:3])
        dnu = abs(float(ds.poisson_ratio) - float(ds.poisson_ratio_oracle))
        worst = max(worst, dev)
        vals = " | ".join(f"{float(ds[k]):.5f} / {float(ds[k + '_oracle']):.5f}"
                          for k in CELL_FACTORS)
        lines.append(f"| {kind} | {phi:.3f} | {lam:g} | {alpha:g} | {n_p} | {coord:.4f} | "
                     f"{vals} | {dev:.1e} (ν: {dnu:.1e} absolute) |")
    lines += ["", f"The dynamic cell reproduces the static oracle to {worst:.1e} at worst in "
              "the three moduli (the non-affine fluctuations' inertia at ω₁/ω = 30 and the "
              "finite strain amplitude), and the cubic lattice's closed forms C66 = α/2, "
              "C33 = 1, K = 1/3, ν = 0.", ""]
    # ---- slab convergence
    ns = [r[0] for r in cubic]
    exc = [r[2] / r[3] - 1 for r in cubic]
    lines += ["## The slab's β against the bulk factor", "",
              "Cubic slab (α = 1, N particle layers, plates included; H = (N − 1)L): the analytic "
              "β = α(N−1)/(2N−3) (tibpm.mechanics.micro_macro, derivation in its docstring), "
              "the network solve of the same slab, and the excess over the bulk α/2, which is "
              "exactly 1/(2N − 3): first order in L/H. Calibration error: a material calibrated "
              "with the slab's β (k = G/β_slab) and used where the bulk factor holds responds "
              "with β_bulk/β_slab − 1.", "",
              "| N | analytic β | network β | β/β_bulk − 1 | calibration error in bulk |",
              "|---|---|---|---|---|"]
    for n, beta_a, beta_n, bulk_f in cubic:
        lines.append(f"| {n} | {beta_a:.6f} | {beta_n:.6f} | {beta_n / bulk_f - 1:.4%} | "
                     f"{float(slab_calibration_error(beta_n, bulk_f)):+.3%} |")
    lines += ["", f"Fitted rate (cubic, the last four N): β/β_bulk − 1 ∝ N^−"
              f"{fit_rate(ns[-4:], exc[-4:]):.2f}.", ""]
    phi, lam, lateral, seeds, alpha = rand_cfg
    rh = [r[0] for r in rand]
    rex = [r[2] / r[5] - 1 for r in rand]
    lines += [f"Random slab (φ = {phi:.3f}, λ = {lam}, α = {alpha:g}, lateral "
              f"{lateral} × {lateral} cells of the particle spacing, {len(seeds)} seeds; plates "
              "= the particles within one diameter of the bottom and the top, as the scene builds "
              "them) against the bulk factor of the periodic random packing of the same φ, λ "
              "(table above):", "",
              "| layers | H [mm] | shear β | β/β_bulk − 1 | H/(H − d) − 1 | calibration error "
              "in bulk | compression β | β/M_bulk − 1 |", "|---|---|---|---|---|---|---|---|"]
    for n, h, b, sd, bc, bulk_f, m_bulk in rand:
        lines.append(f"| {n} | {h * 1e3:.2f} | {b:.4f} ± {sd:.4f} | {b / bulk_f - 1:+.3%} | "
                     f"{h / (h - 2 * RADIUS) - 1:+.3%} | "
                     f"{float(slab_calibration_error(b, bulk_f)):+.3%} | {bc:.4f} | "
                     f"{bc / m_bulk - 1:+.3%} |")
    lines += ["", f"Fitted rate (random, shear, the last three heights): |β/β_bulk − 1| ∝ "
              f"layers^−{fit_rate(rh[-3:], np.abs(rex[-3:])):.2f}. The random slab's plates "
              "are one particle diameter d thick and rigid, and H is measured between their "
              "centroids, so about d of H is not sheared: the column H/(H − d) − 1 is that "
              "part of the excess; the rest comes from the layers next to the plates (why "
              "they are stiffer, for example the packing's order against the box faces it was "
              "packed in, was not analysed here).", "",
              f"What the slab β costs: calibrated on the default rheometer (cubic, N = 6, "
              f"β = 5/9) a material is {float(slab_calibration_error(5 / 9, 0.5)):+.1%} off in "
              "shear wherever the bulk factor holds (a thick sample, the periodic cell, a flow "
              "geometry); in compression the cubic slab's β equals the bulk uniaxial-strain "
              "factor (1) for every N, so nothing is lost there. The random slab's error at "
              f"{rand[0][0]} layers is {float(slab_calibration_error(rand[0][2], rand[0][5])):+.1%}"
              f" and {float(slab_calibration_error(rand[-1][2], rand[-1][5])):+.1%} at "
              f"{rand[-1][0]}.", ""]
    (out / "bulk_factors.md").write_text("\n".join(lines), encoding="utf-8")


def plot(out, cubic, rand):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    n = np.array([r[0] for r in cubic], float)
    ax.loglog(n, [r[2] / r[3] - 1 for r in cubic], "o", label="cubic, network solve")
    nn = np.linspace(n.min(), n.max(), 200)
    ax.loglog(nn, 1 / (2 * nn - 3), "-", color="C0", lw=0.8, label="cubic, 1/(2N − 3)")
    rn = np.array([r[0] for r in rand], float)
    rex = np.array([r[2] / r[5] - 1 for r in rand])
    err = np.array([r[3] / r[5] for r in rand])
    ax.errorbar(rn, np.abs(rex), yerr=err, fmt="s", color="C1",
                label="random, |β/β_bulk − 1| (mean ± sd)")
    ax.set_xlabel("particle layers N (plates included)")
    ax.set_ylabel("slab shear β / bulk shear factor − 1")
    ax.set_title("rheometer slab → bulk (α = 1, area-matched)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "bulk_factors.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small random samples, 2 seeds")
    ap.add_argument("--out", default=str(ROOT / "results"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    random_n, seeds = (6, [0, 1]) if args.quick else (10, [0, 1, 2])
    bulk = bulk_rows(random_n, seeds, log)
    cubic = cubic_slab_rows([3, 4, 5, 6, 8, 12, 16, 24, 32, 48])
    phi, lam, lateral, alpha = CUBIC_PHI, 1.2, (5 if args.quick else 8), 1.0
    rand_bulk = next(r for r in bulk if r[0] == "random" and r[1] == phi and r[2] == lam
                     and r[3] == alpha)[5][[2, 5]]          # shear C44, uniaxial strain M
    heights = [4, 6, 8, 12] if args.quick else [4, 6, 8, 12, 16, 24]
    rand = random_slab_rows(heights, lateral, phi, lam, seeds, alpha, rand_bulk, log)
    cells = cell_rows(random_n, log)
    write(out, bulk, cubic, rand, (phi, lam, lateral, seeds, alpha), args.quick,
          time.perf_counter() - t0, cells)
    plot(out, cubic, rand)
    log(f"wrote {out / 'bulk_factors.md'} and {out / 'bulk_factors.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
