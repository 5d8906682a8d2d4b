"""Regenerate results/extrusion_die.md: die extrusion of the kernel-stress material
(scenes/extrusion_die_kernel.toml: the gravity_flow Maxwell fluid, a 12 × 4 × 12 mm barrel, a
4 mm slot die, the plate at 2 mm/s, masses × 100): the mass balance (the extrudate's volume
flow ṁ/ρ₀ over the piston's swept rate A_p v_p over the steady window) and the barrel's bulk
density at three resolutions (particle diameter d = 1, 0.8, 2/3 mm), with the wall time.

    PYTHONPATH=. python benchmarks/extrusion_die_report.py [--out DIR] [--only TAG,..]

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
VARIANTS = (("d = 1 mm (default)", "d1", resolution(1e-3)),
            ("d = 0.8 mm", "d08", resolution(0.8e-3)),
            ("d = 2/3 mm", "d067", resolution(2e-3 / 3)))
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
        row.update(particles=int(ds.attrs["particles"]), steps=int(json.loads(ds.attrs["steps"])[0]),
                   record_wall_s=float(ds.attrs["wall_time_s"]), process_wall_s=wall)
    return row


def page(rows: dict, load: str, commit: str) -> str:
    lines = ["| resolution | particles | steps | volume flow / swept rate − 1 | barrel density − 1 "
             "(window end) | barrel density − 1 (window mean) | piston pressure (Pa) | wall "
             "time (s) |", "|---|---|---|---|---|---|---|---|"]
    for label, tag, _ in VARIANTS:
        r = rows.get(tag)
        if r is None:
            continue
        lines.append(f"| {label} | {r['particles']} | {r['steps']} | "
                     f"{100 * (r['mass_balance_ratio'] - 1):+.2f} % | "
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
    rows = {}
    for label, tag, overrides in VARIANTS:
        if only and tag not in only:
            continue
        rows[tag] = run_one(tag, overrides, out)
        print(label, json.dumps(rows[tag]), flush=True)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    (out / "rows.json").write_text(json.dumps(rows, indent=1))
    print(page(rows, load, commit))


if __name__ == "__main__":
    main()
