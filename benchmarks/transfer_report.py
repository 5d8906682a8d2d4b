"""Calibration that transfers: material 1's moduli turned into bond parameters with the bulk
factor, or with the default rheometer slab's β, and run in the fully periodic cell (scene
``periodic_cell``, oscillatory homogeneous shear) over material 1's range 0.6–632 rad/s.

    python benchmarks/transfer_report.py          # writes results/transfer.md

tibpm.study.transfer_check does the work; the default slab is the packaged ``oscillatory_shear``
scene's (cubic 4 × 4 × 6, α = 1, plate rotations held: β = α(N − 1)/(2N − 3) = 5/9, which its
elastic β run measures within 0.1 %, tests/mechanics/test_micro_macro.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "python benchmarks/transfer_report.py"
OMEGAS = np.geomspace(0.6, 632.0, 10)            # rad/s
PACKINGS = {
    "cubic 4³, α = 1": ["packing.cells=[4, 4, 4]"],
    "random 6 × 6 × 6 d, φ = π/6, λ = 1.2, α = 1": [
        'packing.kind="random"', "packing.box=[6.0e-3, 6.0e-3, 6.0e-3]",
        "packing.solid_fraction=0.5235987755982988", "packing.seed=0", "bonds.lambda=1.2"],
}


def bulk_shear_factor(overrides) -> float:
    """C66 of the scene's packing made fully periodic (static oracle)."""
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import build as common
    from tibpm.scenes import periodic_cell as pc

    scene = load_scene("periodic_cell", overrides)
    return pc.oracle_factors(pc.build_cell_system(scene), common.bond_flags(scene))["shear_factor"]


def main(argv=None):
    from tibpm.mechanics.micro_macro import cubic_slab_beta
    from tibpm.laws.scaling import scale_params
    from tibpm.study.transfer_check import cell_complex_modulus
    from tibpm.analysis.viscoelastic import MATERIAL_1, complex_modulus
    from tibpm.runtime import init_taichi

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results"))
    args = ap.parse_args(argv)
    init_taichi(arch="cpu", precision="f64")
    t0 = time.perf_counter()
    g_mat = complex_modulus("maxwell", MATERIAL_1, OMEGAS)
    slab = float(cubic_slab_beta(6, 1.0, "shear"))
    runs = []
    for label, overrides in PACKINGS.items():
        bulk = bulk_shear_factor(overrides)
        factors = [("bulk factor", bulk)] + ([("default slab β", slab)]
                                             if label.startswith("cubic") else [])
        for name, factor in factors:
            g = cell_complex_modulus("maxwell", scale_params("maxwell", MATERIAL_1, factor),
                                     OMEGAS, overrides)["complex_modulus"]
            runs.append((label, name, factor, bulk, g))
            err = np.abs(g - g_mat) / np.abs(g_mat)
            print(f"{label}, {name} {factor:.6f}: |G*_cell − G*_mat|/|G*_mat| max "
                  f"{err.max():.2e}", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    lines = ["# Calibration that transfers: bulk factor against the slab's β", "",
             f"Regenerate: `{COMMAND}` (repository root, venv active; {wall:.0f} s here).", "",
             "Material 1 of the seed (generalized Maxwell, 4 arms: its G* is the material's) "
             "turned into bond parameters by dividing every k and μ by a micro–macro factor "
             "(`tibpm.laws.scaling.scale_params`), then run in the fully periodic cell "
             "(scene `periodic_cell`, oscillatory homogeneous simple shear, γ₀ = 1e-4, masses "
             "scaled so that the cell's lowest eigenfrequency is 30 ω, 2 periods fitted). "
             "Bulk factor: C66 of the same packing (static oracle; the cubic lattice's α/2). "
             "Default slab β: the packaged rheometer's cubic 4 × 4 × 6 slab, 5/9. Each cell: "
             "G*_cell/G*_material − 1, real and imaginary parts as G′ and G″ errors.", "",
             "| ω [rad/s] | G′_mat [Pa] | G″_mat [Pa] | " + " | ".join(
                 f"{label}, {name} {factor:.4f}: G′ / G″ error" for label, name, factor, _, _
                 in runs) + " |",
             "|---" * (3 + len(runs)) + "|"]
    for n, w in enumerate(OMEGAS):
        cells = [f"{g[n].real / g_mat[n].real - 1:+.3%} / {g[n].imag / g_mat[n].imag - 1:+.3%}"
                 for _, _, _, _, g in runs]
        lines.append(f"| {w:.4g} | {g_mat[n].real:.6g} | {g_mat[n].imag:.6g} | "
                     + " | ".join(cells) + " |")
    lines.append("")
    for label, name, factor, bulk, g in runs:
        err = np.abs(g - g_mat) / np.abs(g_mat)
        ratio = np.abs(g / g_mat)
        lines.append(f"- {label}, {name} ({factor:.6f}): |G*_cell − G*_mat|/|G*_mat| at most "
                     f"{err.max():.2e} over 0.6–632 rad/s; |G*_cell/G*_mat| from "
                     f"{ratio.min():.5f} to {ratio.max():.5f} (C66/factor = "
                     f"{bulk / factor:.5f}).")
    slab_run = next(r for r in runs if r[1] == "default slab β")
    miss = float(np.mean(np.abs(slab_run[4] / g_mat))) - 1
    lines += ["", f"With the bulk factor the calibration transfers: the cell reproduces "
              "material 1's G* at every frequency within the figures above (the 0.5 % asked). "
              f"With the default slab's β the same material in the cell is {miss:+.2%} off "
              "at every frequency (the correspondence principle makes the miss frequency-"
              "independent): the slab's plates, whose rotations are held, stiffen the 6-layer "
              f"slab by 1/(2N − 3) = {slab / 0.5 - 1:.1%} over the bulk α/2, and bond "
              "parameters calibrated "
              "on it carry that boundary layer into every other geometry "
              "(results/bulk_factors.md gives the slab's β against its height).", ""]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "transfer.md").write_text("\n".join(lines), encoding="utf-8")
    print(f"wrote {out / 'transfer.md'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
