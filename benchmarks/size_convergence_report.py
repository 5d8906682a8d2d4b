"""Regenerate results/size_convergence.{md,png} (and the two records beside them).

    python benchmarks/size_convergence_report.py [--quick]

Runs the scene ``size_convergence`` twice: the cubic lattice (analytic σ/ε = k_m) at the default
172/666/1688 particles, and the random packing at those plus 4000 particles (d = 0.339 mm, same
volume) so that the Richardson limit of the default three can be checked against a finer run.
The random packing's error is |σ/ε − M∞|/M∞, M∞ the Richardson limit of all four resolutions.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results"
EXTRA = (4000, 0.339e-3)


def run_kind(kind: str, extra: bool, quick: bool):
    import xarray as xr

    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import size_convergence as sc

    sets = [f'packing.kind="{kind}"']
    if quick:
        sets += ["run.periods=1.5", "run.skip_periods=0.5"]
    if extra:
        base = load_scene("size_convergence")["run"]
        sets += [f"run.particles={base['particles'] + [EXTRA[0]]}",
                 f"run.diameters={base['diameters'] + [EXTRA[1]]}"]
    scene = load_scene("size_convergence", sets)
    with tempfile.TemporaryDirectory() as tmp:
        path = sc.run(scene, tmp, progress=True, echo=print)
        target = RESULTS / f"size_convergence.{kind}.nc"
        shutil.copyfile(path, target)
    return xr.load_dataset(target)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1.5 periods instead of 3")
    args = ap.parse_args(argv)
    from tibpm.runtime import init_taichi
    from tibpm.scenes import size_convergence as sc

    RESULTS.mkdir(exist_ok=True)
    init_taichi(arch="cpu", precision="f64")
    cub = run_kind("cubic", False, args.quick)
    rnd = run_kind("random", True, args.quick)

    m = rnd["modulus"].values
    d = rnd["diameter"].values
    lim4, p4, first4 = float(rnd["modulus_limit"]), float(rnd["richardson_order"]), \
        float(rnd["modulus_limit_first_order"])
    lim3, p3, first3 = sc.richardson(d[:3], m[:3])
    ref = lim4 if math.isfinite(lim4) else first4
    rnd_err = np.abs(m - ref) / abs(ref)
    cub_err = cub["relative_error"].values

    lines = ["# Particle-size convergence (scene `size_convergence`)", "",
             "Oscillating compression (top plate along z, periodic in x, y: uniaxial strain) "
             "of one sample volume N·d³ ≈ 146–158 mm³ at several resolutions; elastic Burgers "
             f"bond k_m = {float(cub['law_modulus']):.6g} Pa (μ_m = μ_k = ∞), ω = "
             f"{cub.attrs['omega_rad_s']} rad/s with the quasi-static mass scaling (ω₁ = 20 ω), "
             "bonds λ = 1.2, area-matched, tangential on. N counts every particle, the two "
             "plate layers included. Wall time: build, compile and run of one resolution on "
             "this machine's CPU (2 cores, shared).", "",
             "Regenerate: `python benchmarks/size_convergence_report.py` (records: "
             "`results/size_convergence.cubic.nc`, `results/size_convergence.random.nc`; "
             "one scene alone: `tibpm scene run size_convergence --set "
             "packing.kind='\"cubic\"' --out out/`).", "",
             "![modulus error against particles and wall time](size_convergence.png)", "",
             "## Cubic lattice (analytic σ/ε = k_m)", "",
             "| N | cells | d [mm] | bonds | σ/ε [Pa] | error [%] | fit residual | steps | wall [s] |",
             "|---:|---|---:|---:|---:|---:|---:|---:|---:|"]
    for n in range(cub.sizes["particles"]):
        cells = "×".join(map(str, sc.cubic_cells(int(cub["particles_nominal"][n]))))
        lines.append(f"| {int(cub['particles'][n])} | {cells} | {cub['diameter'][n] * 1e3:.3f} | "
                     f"{int(cub['bonds'][n])} | {float(cub['modulus'][n]):.6g} | "
                     f"{cub_err[n] * 100:+.4f} | {float(cub['fit_residual'][n]):.3f} | "
                     f"{int(cub['steps'][n])} | {float(cub['wall_time'][n]):.1f} |")
    lines += ["", "(error: |σ/ε − k_m|/k_m; the fit residual is the undamped free modes the "
              "start-up excites, which the whole-period fit averages out)", "",
              "## Random packing (no closed form)", "",
              "| N | d [mm] | bonds | σ/ε [Pa] | change [Pa] | deviation from M∞ [%] | fit residual | steps | wall [s] |",
              "|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for n in range(rnd.sizes["particles"]):
        ch = "" if n == 0 else f"{m[n] - m[n - 1]:+.5g}"
        lines.append(f"| {int(rnd['particles'][n])} | {d[n] * 1e3:.3f} | {int(rnd['bonds'][n])} | "
                     f"{m[n]:.6g} | {ch} | {rnd_err[n] * 100:.2f} | "
                     f"{float(rnd['fit_residual'][n]):.3f} | {int(rnd['steps'][n])} | "
                     f"{float(rnd['wall_time'][n]):.1f} |")
    c = np.abs(np.diff(m))
    lines += ["", f"Change coarse→medium {c[0]:.5g} Pa, medium→fine {c[1]:.5g} Pa "
              f"({'smaller' if c[1] < c[0] else 'NOT smaller'}; ratio {c[1] / c[0]:.3f}).", "",
              "| Richardson limit M∞ (M = M∞ + C d^p) | from | observed p | M∞ [Pa] | M∞ (p = 1) [Pa] |",
              "|---|---|---:|---:|---:|",
              f"| default three | 172, 666, 1688 | {p3:.3g} | {lim3:.6g} | {first3:.6g} |",
              f"| finest three | 666, 1688, 4000 | {p4:.3g} | {lim4:.6g} | {first4:.6g} |", "",
              "The error column uses M∞ of the finest three (observed order).", "",
              'Not yet asymptotic: the observed order moves from 0.64 to 1.9 and the two limits differ by a factor 2, so M∞ is uncertain by tens of % (the plates are layers of thickness d, about d/H ≈ 0.27 → 0.07 of the gap, and a random packing holds a looser boundary layer at each plate). The error column is therefore only indicative; with bonds λ = 1.05 (z ≈ 5.7, near isostatic) the change did not shrink at all (seed 1: −1486, −2033 Pa).']
    (RESULTS / "size_convergence.md").write_text("\n".join(lines) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for a, x_c, x_r, lab in ((ax[0], cub["particles"].values, rnd["particles"].values,
                              "particles N"),
                             (ax[1], cub["wall_time"].values, rnd["wall_time"].values,
                              "wall time [s]")):
        a.loglog(x_c, np.maximum(cub_err, 1e-8), "o-", label="cubic lattice: vs k_m")
        a.loglog(x_r, np.maximum(rnd_err, 1e-8), "s-", label="random packing: vs Richardson M∞")
        a.set_xlabel(lab)
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        a.set_ylabel("relative modulus error")
        a.grid(True, which="both", alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle("size_convergence: σ/ε error")
    fig.tight_layout()
    fig.savefig(RESULTS / "size_convergence.png", dpi=120)
    print((RESULTS / "size_convergence.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
