"""Rheometer accuracy against cost: G′/G″ error vs wall time over lattice size, steps per period
(``run.quasi_static_ratio``, ``time.safety_factor``) and integrator (exponential, trapezoidal).

    python benchmarks/rheometer_error.py                 # writes results/rheometer_error.{md,png}
    python benchmarks/rheometer_error.py --sizes 4,6,8,10,12,16

Every run is the packaged ``oscillatory_shear`` scene (material 1, shear) at the three
frequencies 0.6, 19.5 and 632 rad/s on a cubic n×n×n lattice; one warm-up run compiles the
kernels first, so the wall times are those of the sweep (β run included), not of compilation.
The error of a run is the largest over ω of |G′sim/β − G′law|/G′law, of the same for G″, and of
|G*sim/β − G*law|/|G*law|. The table is rewritten after every run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OMEGAS = [0.6, 19.5, 632.0]
COMMAND = "python benchmarks/rheometer_error.py"
BASE_N = 6
#: notes written by hand, kept verbatim under the generated tables (not regenerated)
COMMENTARY = [
    "## Commentary (written at 7c641b5, not regenerated)",
    "",
    "Engine note: during one benchmark pass, compiling `place_prescribed` failed with a Taichi "
    "`IndexError` in `transform_as_kernel` quoting the source of another kernel. That pass ran "
    "while `tibpm/engine/__init__.py` was being edited on disk by another developer (Taichi reads a "
    "kernel's source from the file when it compiles it, and the editable install imports the "
    "working tree). It did not come back without the edits. The benchmark still runs each "
    "configuration in its own process, which also keeps each run's fields apart.",
    "",
    "The findings paragraph of 7c641b5 said the corrected error was of order (ω/ω₁)⁴; the "
    "affine correction it described leaves order 2 in shear (the table above, \"affine mode\"). "
    "The scene now uses the static mode.",
]


def configs(sizes, base_n):
    # small lattices and the variations first, the costly lattices last (the table is
    # rewritten after every run, so a cut-short benchmark still leaves its results)
    out = [("lattice", n, {}) for n in sizes if n <= base_n]
    for qs in (5.0, 10.0, 40.0):
        out.append(("steps/period", base_n, {"run.quasi_static_ratio": qs}))
    for sf in (0.35, 0.9):
        out.append(("steps/period", base_n, {"time.safety_factor": sf}))
    for n in sorted({sizes[0], base_n}):
        out.append(("integrator", n, {"law.integrator": "trapezoidal"}))
    out.append(("integrator", base_n, {"law.integrator": "trapezoidal",
                                       "run.quasi_static_ratio": 10.0}))
    out += [("lattice", n, {}) for n in sizes if n > base_n]
    return out


def one_run(n, settings, out_dir):
    import xarray as xr

    from tibpm.engine import InstabilityError
    from tibpm.scenes.loader import SceneError, load_scene
    from tibpm.scenes import oscillatory_shear as osc

    # no cap on the steps per period: the small-step variations would exceed the default
    ov = [f"packing.cells=[{n}, {n}, {n}]", f"run.omega={OMEGAS!r}",
          "run.max_steps_per_period=1000000"]
    ov += [f"{k}={v!r}" if not isinstance(v, str) else f'{k}="{v}"' for k, v in settings.items()]
    sc = load_scene("oscillatory_shear", ov)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        path = osc.run(sc, out_dir, progress=False, echo=None)
    except (InstabilityError, SceneError) as exc:
        return {"status": f"failed: {str(exc).splitlines()[0][:80]}",
                "wall": time.perf_counter() - t0, "cpu": time.process_time() - c0}
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ds = xr.open_dataset(path).load()
    beta = float(ds.micro_macro_factor)
    gp, gpp = ds.storage_modulus.values / beta, ds.loss_modulus.values / beta
    lp, lpp = ds.storage_modulus_law.values, ds.loss_modulus_law.values
    return {"status": "ok", "wall": wall, "cpu": cpu, "particles": int(ds.attrs["particles"]),
            "beta": beta, "err_gp": float(np.max(np.abs(gp - lp) / lp)),
            "err_gpp": float(np.max(np.abs(gpp - lpp) / lpp)),
            "err": float(np.max(ds.relative_error.values)),
            "spp": (int(ds.steps_per_period.min()), int(ds.steps_per_period.max())),
            "steps": int(ds.steps.sum()),
            "integrator": "trapezoidal" if settings.get("law.integrator") == "trapezoidal"
            else "exponential",
            "qs": settings.get("run.quasi_static_ratio", 20.0),
            "sf": settings.get("time.safety_factor", 0.7)}


RATIOS = (5.0, 10.0, 20.0, 40.0, 80.0)


def exact_lattice_order(n=6, ratios=RATIOS):
    """Inertia error of the linear lattice itself (no time stepping): the exact discrete
    response of the n×n×n slab (tibpm.mechanics.network_solver, elastic bonds, masses as built)
    at ω = ω₁/ratio against its static β, with no correction, the affine correction
    ω² Σ m (z/H)² H/A and the static-mode correction ω² (Σ m ψ² + I ϑ²) H/A. Returns rows
    (mode, ratio, err_none, err_affine, err_static)."""
    import math

    from tibpm.mechanics.network_solver import bond_operators, slab_response
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear as osc

    rows = []
    for mode, axis in (("shear", 0), ("compression", 2)):
        sc = load_scene("oscillatory_shear", [f"packing.cells=[{n}, {n}, {n}]",
                                              f'run.mode="{mode}"'])
        system, h, area = osc.build_slab(sc)
        flags = {"alpha": sc["bonds"]["alpha"], "tangential": True, "moments": False}
        ops = bond_operators(system, **flags)
        static = slab_response(system, osc.PLATE_BOTTOM, osc.PLATE_TOP, axis, h, area, ops=ops)
        free = system.group == 0
        z = system.position[:, 2]
        zeta = (z - z[system.group == osc.PLATE_BOTTOM].mean()) / h
        affine_mass = float(np.sum(system.mass[free] * zeta[free] ** 2))
        k = 1.0e4                                              # Pa, any value
        g0 = static.modulus * k
        omega1 = math.pi / h * math.sqrt(g0 / (system.mass[free].sum() / (area * h)))
        for q in ratios:
            w = omega1 / q
            g = slab_response(system, osc.PLATE_BOTTOM, osc.PLATE_TOP, axis, h, area,
                              law_modulus=k, omega=w, ops=ops).modulus.real
            errs = [abs(g + w ** 2 * m * h / area - g0) / g0
                    for m in (0.0, affine_mass, static.mode_mass)]
            rows.append((mode, q, *errs))
    return rows


def order_lines(n=6):
    """Markdown lines: the exact-lattice table and its observed orders."""
    rows = exact_lattice_order(n)
    lines = ["## Order of the inertia correction", "",
             f"Exact linear response of the {n}³ slab (`tibpm.mechanics.network_solver`: the "
             "bond network's stiffness and mass matrices, plates prescribed, no time "
             "stepping) at ω = ω₁/ratio, ω₁ the scene's estimate, against its static β: "
             "the relative error of G′ with no correction, with the affine mode mass "
             "Σ m (z/H)² (the scene's correction before this page's commit) and with the "
             "static mode's Σ m ψ² + I ϑ² (the scene's correction now). Observed order "
             "p = log₂(err(ratio)/err(2·ratio)).", "",
             "| mode | ω₁/ω | no correction | affine mode | static mode | p affine | p static |",
             "|---|---|---|---|---|---|---|"]
    orders = {}
    for k, (mode, q, e0, ea, es) in enumerate(rows):
        nxt = rows[k + 1] if k + 1 < len(rows) and rows[k + 1][0] == mode else None
        pa = ps = ""
        if nxt:
            pa, ps = f"{np.log2(ea / nxt[3]):.2f}", f"{np.log2(es / nxt[4]):.2f}"
            orders.setdefault(mode, []).append((float(pa), float(ps)))
        lines.append(f"| {mode} | {q:g} | {e0:.3e} | {ea:.3e} | {es:.3e} | {pa} | {ps} |")
    lines.append("")
    for mode, pp in orders.items():
        lines.append(f"- {mode}: the affine correction leaves order {pp[-1][0]:.2f}, the "
                     f"static-mode correction order {pp[-1][1]:.2f} (finest pair of ratios).")
    lines.append("")
    return lines


def sim_order_line(rows):
    """The observed order of the simulated G* error over the ω₁/ω variations at the base size
    (other error sources, the fit and the time step, set a floor: see the table)."""
    pts = sorted((r["qs"], r["err"]) for fam, n, r in rows
                 if r["status"] == "ok" and r["sf"] == 0.7 and r["integrator"] == "exponential"
                 and (fam == "steps/period" or (fam == "lattice" and r["qs"] == 20.0
                                                and n == BASE_N)))
    if len(pts) < 2:
        return ""
    parts = [f"{a:g}→{b:g}: {np.log(ea / eb) / np.log(b / a):.2f}"
             for (a, ea), (b, eb) in zip(pts, pts[1:])]
    return ("Observed order of the simulated G* error in ω₁/ω at the base size (pairs of "
            "ratios): " + ", ".join(parts) + f"; errors {', '.join(f'{e * 100:.4f} %' for _, e in pts)}"
            " at ω₁/ω = " + ", ".join(f"{q:g}" for q, _ in pts) + ". These errors mix the "
            "inertia term with the fit and time-step errors; the correction's own order is in "
            "the exact-lattice table below (\"Order of the inertia correction\").")


def write_md(rows, path, note):
    lines = [
        "# Rheometer error against wall time",
        "",
        f"Regenerate: `{COMMAND}` (from the repository root, venv active; "
        "writes this file and `results/rheometer_error.png`).",
        "",
        "Packaged `oscillatory_shear` scene (material 1, generalized Maxwell, shear), cubic "
        "n×n×n lattice, ω = 0.6, 19.5, 632 rad/s, 3 periods each (1 skipped). Errors are the "
        "largest over the three ω of |G′sim/β − G′law|/G′law, |G″sim/β − G″law|/G″law and "
        "|G*sim/β − G*law|/|G*law|. Wall time: the whole sweep including the elastic β run, "
        "kernels already compiled (each run in its own process, after a one-frequency warm-up run on 4³); CPU time: this process, all threads. "
        "Defaults: quasi_static_ratio 20 (ω₁/ω), safety_factor 0.7, exponential update.",
        "",
        note,
        "",
        sim_order_line(rows),
        "",
        "| family | n³ | particles | integrator | ω₁/ω | safety | steps/period | steps | "
        "wall [s] | CPU [s] | G′ err [%] | G″ err [%] | G* err [%] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for fam, n, r in rows:
        if r["status"] != "ok":
            lines.append(f"| {fam} | {n}³ | | | | | | | {r['wall']:.1f} | {r['cpu']:.1f} | "
                         f"{r['status']} | | |")
            continue
        lines.append(
            f"| {fam} | {n}³ | {r['particles']} | {r['integrator']} | {r['qs']:g} | {r['sf']:g} "
            f"| {r['spp'][0]}–{r['spp'][1]} | {r['steps']} | {r['wall']:.1f} | {r['cpu']:.1f} | "
            f"{r['err_gp'] * 100:.4f} | {r['err_gpp'] * 100:.4f} | {r['err'] * 100:.4f} |")
    lines += [""] + order_lines(BASE_N) + COMMENTARY
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    style = {"lattice": ("C0", "o"), "steps/period": ("C1", "s"), "integrator": ("C2", "^")}
    for ax, key, name in ((axes[0], "err_gp", "G′"), (axes[1], "err_gpp", "G″")):
        for fam, (color, marker) in style.items():
            pts = [(r["wall"], r[key] * 100, n, r) for f, n, r in rows
                   if f == fam and r["status"] == "ok"]
            if not pts:
                continue
            ax.loglog([p[0] for p in pts], [p[1] for p in pts], marker, color=color,
                      linestyle="-" if fam == "lattice" else "none", label=fam)
            for w, e, n, r in pts:
                tag = f"{n}³"
                if fam == "steps/period":
                    tag += f" ω₁/ω={r['qs']:g}" if r["qs"] != 20.0 else f" sf={r['sf']:g}"
                elif fam == "integrator":
                    tag += " trap" + (f" ω₁/ω={r['qs']:g}" if r["qs"] != 20.0 else "")
                ax.annotate(tag, (w, e), fontsize=6, xytext=(3, 2), textcoords="offset points")
        ax.set_xlabel("wall time of the sweep [s]")
        ax.set_title(f"{name}: max error over ω = 0.6, 19.5, 632 rad/s")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("relative error [%]")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="4,6,8,10", help="lattice sizes n (n×n×n cells)")
    ap.add_argument("--base", type=int, default=6, help="lattice size of the step and "
                                                         "integrator variations")
    ap.add_argument("--out", default=str(ROOT / "results"), help="directory for md and png")
    ap.add_argument("--work", default=str(ROOT / "out" / "rheometer_error"),
                    help="directory for the records")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    global BASE_N
    BASE_N = args.base
    if args.one:
        from tibpm.runtime import init_taichi

        init_taichi(arch="cpu", precision="f64")
        n, settings = json.loads(args.one)
        warm = {"run.omega": [632.0]}
        if settings.get("law.integrator"):
            warm["law.integrator"] = settings["law.integrator"]
        one_run(4, warm, Path(args.work) / "warmup")      # compiles the kernels
        print(json.dumps(one_run(n, settings, Path(args.work))))
        return 0
    sizes = [int(s) for s in args.sizes.split(",")]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md, png = out / "rheometer_error.md", out / "rheometer_error.png"

    t_all = time.perf_counter()
    rows = []
    load = os.getloadavg()
    for k, (fam, n, settings) in enumerate(configs(sizes, args.base)):
        # one process per run: a process that builds some twenty Simulations fails to compile
        # a kernel (Taichi IndexError in transform_as_kernel), see results/rheometer_error.md
        cmd = [sys.executable, __file__, "--one", json.dumps([n, settings]),
               "--work", str(Path(args.work) / f"run{k:02d}")]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
        r = json.loads(lines[-1]) if lines else {
            "status": f"crashed: {proc.stderr.strip().splitlines()[-1][:80]}", "wall": 0, "cpu": 0}
        rows.append((fam, n, r))
        print(f"{fam:13s} {n:3d}³ {settings} -> {r['status']}, {r['wall']:.1f} s"
              + (f", G* err {r['err'] * 100:.4f} %" if r["status"] == "ok" else ""),
              file=sys.stderr, flush=True)
        note = (f"Machine: {os.cpu_count()} CPU cores, Taichi CPU backend, f64; load average "
                f"at the start {load[0]:.1f} (other processes shared the cores, so wall times "
                f"are inflated; CPU time is the steadier cost figure). Benchmark wall time "
                f"{time.perf_counter() - t_all:.0f} s.")
        write_md(rows, md, note)
        plot(rows, png)
    print(f"wrote {md} and {png}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
