#!/usr/bin/env python3
"""Extreme cases of every scene: what each one does (rheometer first, then the others).

Each case is the packaged scene (material 1, cubic 4 × 4 × 6 slab) at one frequency, ω = 10
rad/s, 2 periods (1 fitted), with a few keys set to an edge: relaxation times from 1e-12 to
1e6 time steps, a stiffness ratio of 1e12, 12 arms, a floppy and a near-isostatic random
packing, ν = 0.49 (the nodal volumetric term), radii 1 µm and 10 mm, densities 1 and
1e5 kg/m³, friction 0 and 1 (the walls of the issue's list are no rheometer case: its
plates are the slab's own layers, and [[wall]] tables cannot be set from --set). A case is
either refused at load (its message, exit 2 from ``tibpm scene run``) or run: its error
|G*_sim/β − G*_law|/|G*_law| against the law's analytic G* and whether it is within the
stated 1 % (inertia (1/quasi_static_ratio)² = 0.25 % plus the fit), warnings shown.

The other scenes' cases (:data:`OTHER_CASES`): walls 1e3× stiffer and softer than the law's
instantaneous modulus, wall friction 0 and 1, run in a short extrusion (a cubic 4 × 4 × 6
column, compression only, about 15 s a case) whose error is the largest |σ − σ_pred|/max σ_pred
against the exact uniaxial-strain prediction of the imposed plate history; the gravity_flow
walls and the floppy packings of the other scenes at load only (their refusal or warning).

Writes results/extreme_cases.md and prints its table. Usage::

    python benchmarks/extreme_cases.py            # every case (a few minutes on 2 cores)
    python benchmarks/extreme_cases.py --only floppy,radius_1um            # print those rows
    python benchmarks/extreme_cases.py --only floppy,radius_1um --update   # and replace them
                                                                           # in the page
"""
from __future__ import annotations

import argparse
import re
import subprocess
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


EXTRUSION = ["packing.cells=[4, 4, 6]", "run.hold_time=0.0", "run.vtk=false",
             "run.snapshots=2", "run.samples=50"]
#: the law's instantaneous modulus in extrusion (4.008e6 Pa) and gravity_flow (2.2e4 Pa)
E_EXTRUSION, E_GRAVITY = 4.008e6, 2.2e4
FLOPPY = ["packing.kind=random", "packing.radius=0.3e-3", "packing.solid_fraction=0.4",
          "bonds.lambda=1.0"]
#: an EPDM-like law: k_e + Σk = 1e8 Pa, its glassy arms relaxed within 0.1 ms (compressed 10 ms)
GLASSY = ["law.k=[9.9e7, 9.5e5]", "law.mu=[990.0, 95.0]", "law.k_e=5.0e4",
          "run.compress_time=0.01"]
#: name -> (scene, what, --set values); extrusion runs, the others load only
OTHER_CASES = {
    "rheometer_stiff_volumetric": ("oscillatory_shear", "nodal volumetric term, K = 1e11 Pa",
                                   ['volumetric.kind="nodal"', "volumetric.bulk_modulus=1e11"]),
    "extrusion_reference": ("extrusion", "walls 1e8 Pa (25× the material), frictionless",
                            EXTRUSION),
    "extrusion_glassy_default": ("extrusion", "a glassy modulus of 1e8 Pa relaxed in 0.1 ms "
                                 "(EPDM-like), default walls (derived: 2e9 Pa), 10 ms",
                                 EXTRUSION + GLASSY),
    "extrusion_glassy_walls_1e8": ("extrusion", "the same at walls of 1e8 Pa (the fixed "
                                   "default before)",
                                   EXTRUSION + GLASSY + ["run.wall_modulus=1e8"]),
    "extrusion_wall_stiffer": ("extrusion", "walls 1e3× stiffer than the material",
                               EXTRUSION + [f"run.wall_modulus={1e3 * E_EXTRUSION:g}"]),
    "extrusion_wall_softer": ("extrusion", "walls 1e3× softer than the material",
                              EXTRUSION + [f"run.wall_modulus={1e-3 * E_EXTRUSION:g}"]),
    "extrusion_friction_0": ("extrusion", "wall friction 0", EXTRUSION + ["run.wall_friction=0.0"]),
    "extrusion_friction_1": ("extrusion", "wall friction 1", EXTRUSION + ["run.wall_friction=1.0"]),
    "gravity_flow_wall_stiffer": ("gravity_flow", "walls 1e3× stiffer than the material",
                                  [f"run.wall_modulus={1e3 * E_GRAVITY:g}"]),
    "gravity_flow_wall_softer": ("gravity_flow", "walls 1e3× softer than the material",
                                 [f"run.wall_modulus={1e-3 * E_GRAVITY:g}"]),
    "extrusion_floppy": ("extrusion", "random packing bonded at contact (λ = 1.0, φ = 0.4)",
                         FLOPPY + ["packing.box=[4e-3, 4e-3, 5e-3]"]),
    "gravity_flow_floppy": ("gravity_flow", "the same", FLOPPY + ["packing.box=[4e-3, 4e-3, 8e-3]"]),
    "size_convergence_floppy": ("size_convergence", "λ = 1.0, φ = 0.4",
                                ["packing.solid_fraction=0.4", "bonds.lambda=1.0"]),
    "gravity_flow_default": ("gravity_flow", "the packaged scene (walls 1e8 Pa, 4.5e3× the "
                             "material)", []),
    "periodic_cell_floppy": ("periodic_cell", "the same as extrusion_floppy",
                             FLOPPY + ["packing.box=[3e-3, 3e-3, 3e-3]"]),
    "periodic_cell_stiff_volumetric": ("periodic_cell", "nodal volumetric term, K = 1e13 Pa "
                                       "(1e7× the static modes' bond)",
                                       ['volumetric.kind="nodal"',
                                        "volumetric.bulk_modulus=1e13"]),
    "free_vibration_floppy": ("free_vibration", "the same, a free body",
                              FLOPPY + ["packing.box=[2e-3, 2e-3, 2e-3]"]),
}


def other_case(scene_name: str, sets: list[str], out: Path) -> dict:
    """One case of :data:`OTHER_CASES`: extrusion run, the others loaded only."""
    import json

    import numpy as np
    import xarray as xr

    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import SceneError, load_scene

    try:
        scene = load_scene(scene_name, sets)
    except SceneError as exc:
        return {"outcome": "refused at load", "message": str(exc), "warnings": []}
    warnings, notes = list(scene.warnings), list(scene.notes)
    if scene_name != "extrusion":
        return {"outcome": "loaded (not run here)" + (", warned" if warnings else "")
                + (", noted" if notes else ""), "warnings": warnings, "notes": notes,
                "message": ""}
    with xr.open_dataset(RUNNERS[scene.runner].run(scene, out, progress=False)) as ds:
        stress, predicted = ds["stress"].values, ds["stress_predicted"].values
        steps = ds.attrs["steps"]
        steps = int(json.loads(steps)[0] if isinstance(steps, str) else steps[0])
    error = float(np.max(np.abs(stress - predicted)) / np.max(np.abs(predicted)))
    within = "within 1 %" if error <= ACCURACY else "OUTSIDE 1 %" + (
        ", warned" if warnings else ", NOT WARNED")
    return {"outcome": f"ran, {steps} steps, {within}", "error": error, "warnings": warnings,
            "notes": notes, "message": ""}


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
    lines = ["| case | what | outcome | error | message or warnings |",
             "|---|---|---|---|---|"]
    for name, what, r in rows:
        err = f"{r['error'] * 100:.3g} %" if "error" in r else "—"
        note = r["message"] or " ".join([f"warning: {w}" for w in r["warnings"]]
                                        + [f"note: {n}" for n in r.get("notes", [])]) or "—"
        lines.append(f"| {name} | {what} | {r['outcome']} | {err} | {note.replace('|', '/')} |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="comma-separated case names")
    ap.add_argument("--out", default="results/extreme_cases.md")
    ap.add_argument("--update", action="store_true",
                    help="with --only: replace (or add) those rows in the page --out, the "
                         "others kept as they were measured")
    args = ap.parse_args()
    names = args.only.split(",") if args.only else list(CASES) + list(OTHER_CASES)
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            if name in CASES:
                what, sets = CASES[name]
                rows.append((name, what, run_case(sets, Path(tmp))))
            else:
                scene_name, what, sets = OTHER_CASES[name]
                rows.append((f"{name}", what, other_case(scene_name, sets, Path(tmp))))
            print(f"{name}: {rows[-1][2]['outcome']}", flush=True)
    text = table(rows)
    print(text)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or "unknown"
    if args.only and args.update:
        text, updated = merged_table(Path(args.out).read_text(), text)
        measured = (f"Rows {', '.join(names)} measured at commit {commit} "
                    f"(`python benchmarks/extreme_cases.py --only {','.join(names)} --update`)"
                    f"; {updated}")
    else:
        measured = f"Measured at commit {commit}."
    if not args.only or args.update:
        Path(args.out).write_text(PAGE.format(table=text, measured=measured))
        print(f"written: {args.out}")


def merged_table(page: str, new: str) -> tuple[str, str]:
    """(the page's table with the rows of ``new`` in place of those of the same case, new
    cases in the order of :data:`CASES` and :data:`OTHER_CASES`; what the other rows are)."""
    row = re.compile(r"^\| (\S+) \|")
    old = {m.group(1): line for line in page.splitlines()
           if (m := row.match(line)) and m.group(1) != "case"}
    fresh = {m.group(1): line for line in new.splitlines()
             if (m := row.match(line)) and m.group(1) != "case"}
    order = list(CASES) + list(OTHER_CASES)
    lines = new.splitlines()[:2] + [fresh.get(n, old.get(n)) for n in order
                                     if n in fresh or n in old]
    before = re.search(r"^(Measured at commit \S+?)\.?$", page, re.M)
    earlier = re.search(r"^Rows .*$", page, re.M)
    if before:
        rest = f"the other rows as before: {before.group(1)[0].lower() + before.group(1)[1:]}."
    elif earlier:   # carry the earlier updates' rows that this one did not rerun
        parts = earlier.group(0).split("; ")
        kept = []
        for part in parts[:-1]:
            m = re.match(r"[Rr]ows (.+?) (?:measured )?at commit (\S+) (\(`[^`]*`\))$", part)
            names = [n for n in m.group(1).split(", ") if n not in fresh] if m else []
            if names:
                kept.append(f"rows {', '.join(names)} at commit {m.group(2)} {m.group(3)}")
        rest = "; ".join(kept + [parts[-1]])
    else:   # a page of a full run that named no commit: the last commit that wrote it
        last = subprocess.run(["git", "log", "-1", "--format=%h", "--", "results/extreme_cases.md"],
                              capture_output=True, text=True).stdout.strip() or "unknown"
        rest = f"the other rows as the full run at commit {last} measured them."
    return "\n".join(lines), rest


PAGE = """# Extreme cases of every scene

The rheometer rows (the first 16): the packaged `oscillatory_shear` scene (material 1, a cubic
4 × 4 × 6 slab) at ω = 10 rad/s, 2 periods (the second fitted), each case with a few keys at an
edge. A case is refused at load, before any simulation (`tibpm scene run` exits 2 with the
message shown), or it runs and its error |G*_sim/β − G*_law|/|G*_law| against the law's
analytic G* is given, with the warnings it printed; the stated accuracy is 1 % (the inertia
left by quasi_static_ratio = 20 is about 0.25 %, plus the fit over one period). The other rows:
a short extrusion (a cubic 4 × 4 × 6 column, compression only) whose error is the largest
|σ − σ_pred|/max σ_pred against the exact uniaxial-strain prediction of the imposed plate
travel (stated accuracy 1 %), and the other scenes' cases at load only.

{table}

{measured}

The exponential update is exact for any arm, so relaxation times from 1e-12 to 1e6 time steps
and a stiffness ratio of 1e12 run at the accuracy of material 1; a stiff arm under the
trapezoidal update is refused by the step budget naming the arm and the integrator that is
not limited by it, and a stiff volumetric term is refused naming the term (the bonds alone
would take a longer step), in the rheometer and the periodic cell alike. A floppy network is
refused naming its rattlers and coordination in every scene but free_vibration, whose free
bodies are warned about (their floppy modes ring at zero frequency); a near-isostatic one runs
with a warning. Radius, density and a shear-invisible volumetric term (a cubic lattice sheared
changes no volume) leave the error of material 1 unchanged: the quasi-static mass scaling makes
the run scale-free, so these rows test that nothing overflows, not a new accuracy. The
rheometer holds no contacts or walls, so its friction cases are refused by name; walls and
friction are tried in the cup scenes. A wall 1e3× stiffer than the material runs within 1 %
with a note that it sets Δt (about 2× more steps) and the wall modulus below which it would
not: a cost, not an error (the packaged gravity_flow's walls, 4.37× more steps than its bonds
need, give the flow rate and axial viscosity of 5e6 Pa walls to 13 digits), so it is a note,
not a warning. The default walls (`run.wall_modulus` = 0) are max(1e8 Pa, 20 × the law's
glassy modulus): material 1 keeps 1e8 Pa, and an EPDM-like law of glassy modulus 1e8 Pa gets
2e9 Pa, 1.1 % off at the first sample (0.2 ms) and 0.15–0.17 % after it, where the fixed 1e8 Pa
walls of before are 29.9 % off; both are warned about, at the same steps (the bonds set Δt).
Walls soft enough to err the stress by more than 0.5 % of the largest are warned
about before the run, with the estimate and the E that would do: in extrusion the plate's
travel stepped between the sample and the walls' Hertz overlaps at every sample
(`tibpm.mechanics.wall_compliance`; the estimates in the rows above are 60–100 % of the
errors measured, the most at the first sample, where the overlap is steep in the load and a
glassy law's stress is large at a small strain: so a glassy law at its derived walls is
warned about), in gravity_flow the overlap's share of the strain under the column's weight.
The soft walls' run matches the prediction of the measured sample strain. Wall friction 0 and 1 give the same answer: the frictionless cubic
column under uniaxial strain does not slide on its side walls.

Regenerate: `python benchmarks/extreme_cases.py`
"""

if __name__ == "__main__":
    main()
