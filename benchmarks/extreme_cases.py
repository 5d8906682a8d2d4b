#!/usr/bin/env python3
"""Extreme cases of the rheometer (scene ``oscillatory_shear``): what each one does.

Each case is the packaged scene (material 1, cubic 4 × 4 × 6 slab) at one frequency, ω = 10
rad/s, 2 periods (1 fitted), with a few keys set to an edge: relaxation times from 1e-12 to
1e6 time steps, a stiffness ratio of 1e12, 12 arms, a floppy and a near-isostatic random
packing, ν = 0.49 (the nodal volumetric term), radii 1 µm and 10 mm, densities 1 and
1e5 kg/m³, friction 0 and 1 (the walls of the issue's list are no rheometer case: its
plates are the slab's own layers, and [[wall]] tables cannot be set from --set). A case is
either refused at load (its message, exit 2 from ``tibpm scene run``) or run: its error
|G*_sim/β − G*_law|/|G*_law| against the law's analytic G* and whether it is within the
stated 1 % (inertia (1/quasi_static_ratio)² = 0.25 % plus the fit), warnings shown.

Writes results/extreme_cases.md and prints its table. Usage::

    python benchmarks/extreme_cases.py            # every case (a few minutes on 2 cores)
    python benchmarks/extreme_cases.py --only floppy,radius_1um
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

BASE = ["run.omega=[10.0]", "run.periods=2.0", "run.skip_periods=1.0"]
RANDOM = ["packing.kind=random", "packing.box=[3.0e-3, 3.0e-3, 4.0e-3]",
          "packing.radius=0.3e-3"]
M1_K, M1_MU = "[3067.0, 13890.0, 3980000.0, 4065.6]", "[3711.0, 108.7, 63.1, 373.4]"
#: the stated accuracy of a run (relative error of G*)
ACCURACY = 0.01

CASES = {
    "material_1": ("material 1 as packaged", []),
    "tau_1e-12_dt": ("an arm with τ = 1e-12 Δt (μ = 1e-13 Pa·s, k = 1e4 Pa)",
                     [f"law.k=[3067.0, 13890.0, 1.0e4, 4065.6]",
                      "law.mu=[3711.0, 108.7, 1.0e-13, 373.4]"]),
    "tau_1e6_dt": ("an arm with τ = 1e6 Δt (τ = 100 s)",
                   ["law.k=[3067.0, 13890.0, 1.0e4, 4065.6]",
                    "law.mu=[3711.0, 108.7, 1.0e6, 373.4]"]),
    "stiffness_ratio_1e12": ("k_e = 1e-3 Pa beside an arm of 1e9 Pa (τ = 1 s)",
                             ["law.k=[1.0e9]", "law.mu=[1.0e9]", "law.k_e=1.0e-3"]),
    "twelve_arms": ("12 arms, τ from 1e-6 to 1e5 s, k 1e3 Pa each",
                    ["law.k=[" + ", ".join(["1.0e3"] * 12) + "]",
                     "law.mu=[" + ", ".join(f"1.0e{e}" for e in range(-3, 9)) + "]"]),
    "stiff_arm_trapezoidal": ("material 1, fast arm 1000× stiffer, trapezoidal update",
                              ["law.k=[3067, 13890, 3.98e9, 4065.6]",
                               'law.integrator="trapezoidal"']),
    "stiff_arm_exponential": ("the same, exponential update",
                              ["law.k=[3067, 13890, 3.98e9, 4065.6]"]),
    "floppy": ("random packing bonded at contact (λ = 1.0, φ = 0.4)",
               RANDOM + ["packing.solid_fraction=0.4", "bonds.lambda=1.0"]),
    "near_isostatic": ("random packing, λ = 1.01, φ = 0.5 (coordination 4.9)",
                       RANDOM + ["packing.solid_fraction=0.5", "bonds.lambda=1.01"]),
    "nu_0.49": ("nodal volumetric term, K = 24.8 × the law's modulus at 10 rad/s (ν = 0.49)",
                ['volumetric.kind="nodal"', "volumetric.bulk_modulus=4.7e5"]),
    "radius_1um": ("particle radius 1 µm", ["packing.radius=1.0e-6"]),
    "radius_10mm": ("particle radius 10 mm", ["packing.radius=1.0e-2"]),
    "density_1": ("density 1 kg/m³", ["material.density=1.0"]),
    "density_1e5": ("density 1e5 kg/m³", ["material.density=1.0e5"]),
    "friction_0": ("contacts, friction 0", ['contacts.model="hertz"',
                                            "contact_material.friction=0.0"]),
    "friction_1": ("contacts, friction 1", ['contacts.model="hertz"',
                                            "contact_material.friction=1.0"]),
}


def run_case(sets: list[str], out: Path) -> dict:
    """{"outcome", "error", "warnings", "message"} of one case."""
    import xarray as xr

    from tibpm.engine import InstabilityError
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import SceneError, load_scene

    try:
        scene = load_scene("oscillatory_shear", BASE + sets)
    except SceneError as exc:
        return {"outcome": "refused at load", "message": str(exc), "warnings": []}
    warnings = list(scene.warnings)
    try:
        path = RUNNERS[scene.runner].run(scene, out, progress=False, echo=None)
    except (SceneError, InstabilityError) as exc:
        return {"outcome": "refused in the run", "message": str(exc), "warnings": warnings}
    with xr.open_dataset(path) as ds:
        error = float(ds["relative_error"].values.max())
        steps = int(ds["steps_per_period"].values.max())
    within = "within 1 %" if error <= ACCURACY else "OUTSIDE 1 %"
    return {"outcome": f"ran, {steps} steps/period, {within}", "error": error,
            "warnings": warnings, "message": ""}


def table(rows) -> str:
    lines = ["| case | what | outcome | error of G* | message or warnings |",
             "|---|---|---|---|---|"]
    for name, what, r in rows:
        err = f"{r['error'] * 100:.3g} %" if "error" in r else "—"
        note = r["message"] or " ".join(f"warning: {w}" for w in r["warnings"]) or "—"
        lines.append(f"| {name} | {what} | {r['outcome']} | {err} | {note.replace('|', '/')} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument("--out", default="results/extreme_cases.md")
    args = ap.parse_args()
    names = args.only.split(",") if args.only else list(CASES)
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            what, sets = CASES[name]
            rows.append((name, what, run_case(sets, Path(tmp))))
            print(f"{name}: {rows[-1][2]['outcome']}", flush=True)
    text = table(rows)
    print(text)
    page = PAGE.format(table=text)
    if not args.only:
        Path(args.out).write_text(page)
        print(f"written: {args.out}")


PAGE = """# Extreme cases of the rheometer

The packaged `oscillatory_shear` scene (material 1, a cubic 4 × 4 × 6 slab) at ω = 10 rad/s,
2 periods (the second fitted), each case with a few keys at an edge. A case is refused at load,
before any simulation (`tibpm scene run` exits 2 with the message shown), or it runs and its
error |G*_sim/β − G*_law|/|G*_law| against the law's analytic G* is given, with the warnings
it printed; the stated accuracy is 1 % (the inertia left by quasi_static_ratio = 20 is about
0.25 %, plus the fit over one period).

{table}

The exponential update is exact for any arm, so relaxation times from 1e-12 to 1e6 time steps
and a stiffness ratio of 1e12 run at the accuracy of material 1; a stiff arm under the
trapezoidal update is refused by the step budget naming the arm and the integrator that is
not limited by it. A floppy network is refused naming its rattlers and coordination; a
near-isostatic one runs with a warning. Radius, density and a shear-invisible volumetric
term (a cubic lattice sheared changes no volume) leave the error of material 1 unchanged: the
quasi-static mass scaling makes the run scale-free, so these rows test that nothing overflows,
not a new accuracy. The rheometer holds no contacts or walls, so the
friction cases are refused by name, and a wall 1e3× stiffer or softer than the material is no
rheometer case (its plates are the slab's own layers); the other scenes (gravity_flow,
extrusion, where contacts and walls live) are not in this table yet.

Regenerate: `python benchmarks/extreme_cases.py`
"""

if __name__ == "__main__":
    main()
