"""Regenerate results/extrusion_die.md: die extrusion of the kernel-stress material
(scenes/extrusion_die_kernel.toml: the gravity_flow Maxwell fluid, a 12 × 4 × 12 mm barrel, a
4 mm slot die, the plate at 2 mm/s, masses × 100): the mass balance (the extrudate's volume
flow ṁ/ρ₀ over the piston's swept rate A_p v_p over the steady window) and the barrel's bulk
density at three resolutions (particle diameter d = 1, 0.8, 2/3 mm), with the wall time.

    PYTHONPATH=. python benchmarks/extrusion_die_report.py [--out DIR] [--only TAG,..]

(and the same with the side walls not the kernel's mirror planes at d = 1 and 0.8 mm; --only
runs the tags named and keeps the other rows of DIR/rows.json.)

Runs on Taichi's CPU arch, f64, one run per process (the CLI); prints the load average with the
timings.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "extrusion_die_kernel.toml"
#: barrel 12 mm (x) × 4 mm (y) × 12 mm (z); the slot 4 mm: whole particles at each d
WIDTH, DEPTH, HEIGHT = 12e-3, 4e-3, 12e-3


def resolution(d: float) -> list[str]:
    """Overrides of a cubic lattice of diameter d (m) filling the barrel."""
    cells = [round(WIDTH / d), round(DEPTH / d), round(HEIGHT / d)]
    return [f"packing.cells={cells}", f"packing.radius={d / 2!r}"]


#: (label, tag, overrides)
NO_MIRRORS = ["run.wall_mirrors=false", "time.safety_factor=0.7"]
VARIANTS = (("d = 1 mm (default)", "d1", resolution(1e-3)),
            ("d = 0.8 mm", "d08", resolution(0.8e-3)),
            ("d = 2/3 mm", "d067", resolution(2e-3 / 3)),
            ("d = 1 mm, Hertz walls alone (no mirrors)", "d1nm", resolution(1e-3) + NO_MIRRORS),
            ("d = 0.8 mm, Hertz walls alone (no mirrors)", "d08nm",
             resolution(0.8e-3) + NO_MIRRORS))
FIELDS = ("mass_balance_ratio", "barrel_density_ratio_end", "barrel_density_ratio_mean",
          "piston_pressure_mean", "slot_reynolds_number", "slot_weissenberg_number")


def run_one(tag: str, overrides: list[str], out: Path) -> dict:
    args = [sys.executable, "-m", "tibpm.cli.main", "scene", "run", str(SCENE), "--quiet",
            "--out", str(out / tag)] + [a for o in overrides for a in ("--set", o)]
    t0 = time.perf_counter()
    subprocess.run(args, cwd=ROOT, check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - t0
    with xr.open_dataset(out / tag / "extrusion_die_kernel.nc") as ds:
        row = {k: float(ds[k]) for k in FIELDS}
        row["mass_balance_ratio_late"] = late_balance(ds)
        row.update(particles=int(ds.attrs["particles"]), steps=int(json.loads(ds.attrs["steps"])[0]),
                   record_wall_s=float(ds.attrs["wall_time_s"]), process_wall_s=wall)
    return row


#: the later window (fractions of the compression time) of the second balance column
LATE = (0.4, 1.0)


def late_balance(ds) -> float:
    """The mass balance over the window :data:`LATE` from the record's series (the
    least-squares slope of extruded_mass over ρ₀, over A_p v_p)."""
    import numpy as np

    t, m = ds.time.values, ds.extruded_mass.values
    t_c = float(json.loads(ds.attrs["time_step_s"])[0]) * int(json.loads(ds.attrs["steps"])[0])
    sel = (t >= LATE[0] * t_c - 1e-9) & (t <= LATE[1] * t_c + 1e-9)
    slope = np.polyfit(t[sel], m[sel], 1)[0]
    return float(slope / float(ds.attrs["bulk_density_kg_m3"]) / float(ds.swept_rate_steady))


def page(rows: dict, load: str, commit: str) -> str:
    lines = ["| resolution | particles | steps | volume flow / swept rate − 1 | the same over "
             f"{LATE[0]:g}–{LATE[1]:g} t_c | barrel density − 1 (window end) | barrel density − 1 "
             "(window mean) | piston pressure (Pa) | wall time (s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, tag, _ in VARIANTS:
        r = rows.get(tag)
        if r is None:
            continue
        lines.append(f"| {label} | {r['particles']} | {r['steps']} | "
                     f"{100 * (r['mass_balance_ratio'] - 1):+.2f} % | "
                     f"{100 * (r['mass_balance_ratio_late'] - 1):+.2f} % | "
                     f"{100 * (r['barrel_density_ratio_end'] - 1):+.2f} % | "
                     f"{100 * (r['barrel_density_ratio_mean'] - 1):+.2f} % | "
                     f"{r['piston_pressure_mean']:.0f} | {r['process_wall_s']:.0f} |")
    return "\n".join(lines) + f"\n\nCommit {commit}; load average (1, 5, 15 min) {load}.\n"


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="out/extrusion_die")
    ap.add_argument("--only", default="")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    only = set(filter(None, a.only.split(",")))
    kept = out / "rows.json"   # rows of earlier runs into the same folder (--only) stay
    rows = json.loads(kept.read_text()) if only and kept.exists() else {}
    for label, tag, overrides in VARIANTS:
        if only and tag not in only:
            continue
        rows[tag] = run_one(tag, overrides, out)
        print(label, json.dumps(rows[tag]), flush=True)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    kept.write_text(json.dumps(rows, indent=1))
    print(page(rows, load, commit))


if __name__ == "__main__":
    main()
