"""The nodal volumetric term's bulk response, elastic and with a bulk law, against its analytic
answer, with run times (issue 15; writes markdown to stdout).

A periodic cell (scene ``periodic_cell``, material 1's Maxwell bonds) under an oscillatory
volumetric strain: the cell's K*_cell = (tr σ/3)/(3ε₀) minus the bonds' share (the static
oracle's bulk factor × G*_law(ω)) is the term's K*(ω): K (real) for the elastic term, the bulk
law's K*(ω) with ``[volumetric_law]``.

    python benchmarks/bulk_response_report.py > results/bulk_response.md
"""

from __future__ import annotations

import subprocess
import time

import numpy as np

OMEGAS = [1.0, 10.0, 100.0, 1000.0]            # rad/s
K_ELASTIC = 1.0e5                               # Pa
BULK_LAW = {"k": [2.0e5], "mu": [2.0e3], "k_e": 1.0e5}   # Pa, Pa·s: τ = 10 ms
CASES = {
    "elastic K = 1e5 Pa": [("volumetric.bulk_modulus", K_ELASTIC)],
    "bulk law (Maxwell)": [("volumetric.kind", "nodal"), ("volumetric_law.name", "maxwell")]
    + [(f"volumetric_law.{k}", v) for k, v in BULK_LAW.items()],
}
PACKINGS = {
    "cubic 3³": [("packing.cells", [3, 3, 3])],
    "cubic 6³": [("packing.cells", [6, 6, 6])],
    "random φ 0.55 (periodic)": [("packing.kind", "random"), ("packing.box", [3e-3] * 3),
                                 ("packing.solid_fraction", 0.55), ("packing.seed", 5),
                                 ("packing.radius", 0.3e-3), ("packing.radius_std", 0.05e-3),
                                 ("bonds.lambda", 1.15)],
}


def main():
    from tibpm.laws import make_law
    from tibpm.runtime import init_taichi
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import periodic_cell as pc

    init_taichi("cpu")
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    t0 = time.perf_counter()
    rows = []
    for pname, packing in PACKINGS.items():
        omegas = OMEGAS if pname == "cubic 3³" else [100.0]
        for cname, extra in CASES.items():
            for omega in omegas:
                scene = load_scene("periodic_cell", packing + [("run.mode", "oscillatory"),
                                                               ("run.periods", 2.0)] + extra)
                res = pc.oscillatory_bulk_modulus(scene, omega)
                added = res["bulk_modulus"] - res["bonds"]
                expected = (K_ELASTIC + 0j if "elastic" in cname else
                            complex(make_law("maxwell", BULK_LAW).complex_modulus(omega)))
                err = abs(added - expected) / abs(expected)
                rows.append((pname, cname, omega, res["bonds"], added, expected, err,
                             res["steps"], res["wall_time_s"]))
    print("# The nodal volumetric term's bulk response: elastic as set, or the bulk law's K*(ω)\n")
    print("Regenerate: `python benchmarks/bulk_response_report.py > results/bulk_response.md` "
          f"(measured at {commit}, {time.strftime('%Y-%m-%d')}, 2-core CPU, Taichi CPU f64; "
          f"{time.perf_counter() - t0:.0f} s in all).\n")
    print("A periodic cell of material 1's Maxwell bonds under a volumetric strain ε₀ sin ωt "
          "(ε₀ = 1e-4, 2 periods, the first fitted out): the term's share of the cell's bulk "
          "modulus, K*_cell − (oracle bulk factor × G*_law(ω)), against K (elastic term) or the "
          f"bulk law's K*(ω) (Maxwell: k = {BULK_LAW['k'][0]:g} Pa, μ = {BULK_LAW['mu'][0]:g} "
          f"Pa·s, k_e = {BULK_LAW['k_e']:g} Pa). On the cubic lattice the volumetric strain is "
          "affine at every node, so the answer is exact; the random packing relaxes "
          "non-affinely, which the term constrains, so its share there differs from K by that "
          "relaxation (measured, not predicted).\n")
    print("| packing | term | ω [rad/s] | bonds' K* [Pa] | term's K*, measured [Pa] | expected [Pa] "
          "| relative error | steps | wall time [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for p, c, w, b, a, e, err, steps, wall in rows:
        print(f"| {p} | {c} | {w:g} | {b.real:.5g} + {b.imag:.4g}i | {a.real:.6g} + "
              f"{a.imag:.4g}i | {e.real:.6g} + {e.imag:.4g}i | {err:.1e} | {steps} | "
              f"{wall:.1f} |")
    print("\nThe elastic term's loss part is the measured imaginary part of its share: "
          "compare it with K. Tests: `tests/engine/test_nodal_volume_bulk_law.py` (1 % bounds).")


if __name__ == "__main__":
    main()
