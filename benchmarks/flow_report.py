"""Regenerate results/flow_bonds.md and results/flow_bonds.png: lubricated squeeze flow (scene
``squeeze_flow``, run.material = "bonds": the bonded network) of the gravity_flow Maxwell fluid (η₀ = 110 Pa·s, material moduli) from
h₀ = 10 mm to h/h₀ = 0.4 at 2 mm/s, F h²/(3 v V₀) and the volume against the exact answers, at
three resolutions with the flowing nodal-volume term, at the coarsest without it, and with bond
renewal (a transient network with a contact core) at three resolutions, with the renewed
networks' structure.

    PYTHONPATH=. python benchmarks/flow_report.py [--out DIR] [--page-only]   (repository root)

Runs on Taichi's CPU arch, f64, in one process; prints the load average with the timings.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
GAPS = ("90", "70", "50", "40")


def cubic(n: int) -> list[str]:
    """Overrides of the bonded network on a cubic lattice n a side filling the 10 mm box."""
    return ['run.material="bonds"', f"packing.cells=[{n}, {n}, {n}]",
            f"packing.radius={5e-3 / n!r}"]


RANDOM = ['run.material="bonds"', 'packing.kind="random"', "packing.box=[10e-3, 10e-3, 10e-3]",
          "packing.solid_fraction=0.55", "packing.radius=0.6e-3", "bonds.lambda=1.2"]
#: bond renewal with a contact core: bonds past 10 % strain or beyond the bonding distance
#: λ (r_i + r_j) (λ = 1.2) break and re-form stress-free there; frictionless Hertz contacts
#: between every pair touching at 0.7 (r_i + r_j), E = 100 kPa, Δt taken at 10 % overlap;
#: time.safety_factor 0.35 (at 0.7 the renewed networks go unstable late in the squeeze)
RENEWAL = ["renewal.stretch=0.1", "renewal.lambda=1.2", "renewal.break_beyond_reach=true",
           'contacts.model="hertz"', "contacts.tangential=false", "contacts.exclude_bonded=false",
           "contacts.reach=0.7", "contacts.max_overlap=0.1", "contact_material.E=1e5",
           "contact_material.restitution=0.5", "time.safety_factor=0.35"]
#: the same renewal with contacts at the particle surfaces (reach 1), E = 20 kPa
SURFACE_CONTACTS = (RENEWAL[:6] + ["contact_material.E=2e4", "contact_material.restitution=0.5",
                                   "time.safety_factor=0.35"])
#: (label, tag, overrides, keep the [volumetric] term)
VARIANTS = (
    ("flowing nodal volume, cubic 6³", "flow6", cubic(6), True),
    ("flowing nodal volume, cubic 8³", "flow8", cubic(8), True),
    ("flowing nodal volume, cubic 10³ (default)", "flow10", cubic(10), True),
    ("flowing nodal volume, random φ = 0.55, d = 1.2 mm, λ = 1.2", "random", RANDOM, True),
    ("nodal volume of the tetrahedra at rest, cubic 6³", "rest6",
     cubic(6) + ["run.retessellate_strain=0"], True),
    ("no volume term, cubic 6³", "none6", cubic(6) + ["run.retessellate_strain=0"], False),
    ("renewal + contact core, cubic 6³", "renew6", cubic(6) + RENEWAL, True),
    ("renewal + contact core, cubic 8³", "renew8", cubic(8) + RENEWAL, True),
    ("renewal + contact core, cubic 10³", "renew10", cubic(10) + RENEWAL, True),
    ("renewal + contact core, random φ = 0.55, d = 1.2 mm, λ = 1.2", "renew_random",
     RANDOM + RENEWAL, True),
    ("renewal + contacts at the surfaces (E = 20 kPa), cubic 6³", "surface6",
     cubic(6) + SURFACE_CONTACTS, True),
)


def run_variant(tag, overrides, keep_term, out: Path, page_only: bool):
    """(record, wall time s) of the squeeze with ``overrides``; a run that goes unstable keeps
    its partial record."""
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import load_scene

    folder = out / tag
    if not page_only:
        scene = load_scene("squeeze_flow", overrides)
        if not keep_term:
            scene = dataclasses.replace(scene, sections={k: v for k, v in scene.sections.items()
                                                         if k != "volumetric"})
        t0 = time.perf_counter()
        try:
            RUNNERS[scene.runner].run(scene, folder, progress=False)
        except Exception as exc:  # an unstable run: its partial record is the result
            if getattr(exc, "record_path", None) is None:
                raise
        wall = time.perf_counter() - t0
        (folder / "wall_time").write_text(f"{wall}\n")
    ds = xr.open_dataset(folder / "squeeze_flow.nc").load()
    return ds, float((folder / "wall_time").read_text())


def row(label, ds, wall) -> str:
    eta = [f"{float(ds[f'apparent_viscosity_at_{g}']):.1f}" for g in GAPS]
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    reached = "" if ds.attrs["status"] == "complete" else f" (unstable at h/h₀ = {ratio[-1]:.2f})"
    dev = float(np.max(np.abs(ds.volume.values / ds.attrs["initial_volume_m3"] - 1)))
    per_step = ds.attrs["seconds_per_step"]
    rebuild = ds.attrs.get("tetrahedra_rebuild_seconds", 0.0) / max(ds.attrs["steps"], 1)
    renewal = ds.attrs.get("renewal_seconds", 0.0) / max(ds.attrs["steps"], 1)
    return (f"| {label}{reached} | {ds.attrs['particles']} | {' | '.join(eta)} | {100 * dev:.2f} | "
            f"{ds.attrs['steps']} | {1e3 * per_step:.2f} | {1e3 * rebuild:.3f} | "
            f"{1e3 * renewal:.3f} | {wall:.0f} |")


#: the gap ratios of the structure table
STRUCTURE_GAPS = (1.0, 0.7, 0.4)


def structure_row(label, ds) -> str | None:
    """The renewed network's coordination 2B/N, ⟨m_z²⟩, Σ|d|³ over its start and the closest
    approach at :data:`STRUCTURE_GAPS` (None without renewal)."""
    if "coordination" not in ds:
        return None
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    at = [int(np.argmin(np.abs(ratio - g))) for g in STRUCTURE_GAPS]
    cube = ds.bond_cube_sum.values / ds.bond_cube_sum.values[0]

    def cells(values, fmt):
        return " / ".join(format(float(values[k]), fmt) for k in at)

    return (f"| {label} | {cells(ds.coordination.values, '.2f')} | "
            f"{cells(ds.fabric_zz.values, '.3f')} | {cells(cube, '.2f')} | "
            f"{cells(ds.closest_approach.values, '.2f')} | {int(ds.renewal_broken.values[-1])} |")


def plot(records, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    for label, ds in records:
        ratio = ds.gap.values / ds.attrs["initial_gap_m"]
        a.plot(ratio[1:], ds.apparent_viscosity.values[1:], label=label)
        b.plot(ratio, ds.volume.values / ds.attrs["initial_volume_m3"], label=label)
    ds = records[0][1]
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    lodge = ds.plate_force_lodge.values * ds.gap.values ** 2 / (
        3 * ds.attrs["plate_speed_m_s"] * ds.attrs["initial_volume_m3"])
    a.plot(ratio[1:], lodge[1:], "k--", label="Lodge (exact)")
    a.axhline(110.0, color="k", lw=0.8, label="η₀ (incompressible Newtonian)")
    a.set(xlabel="h/h₀", ylabel="F h²/(3 v V₀) [Pa·s]", ylim=(0, 250), xlim=(1.0, 0.4))
    b.set(xlabel="h/h₀", ylabel="V/V₀", xlim=(1.0, 0.4))
    a.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "out" / "flow_report"))
    parser.add_argument("--page-only", action="store_true", help="read the records back")
    args = parser.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out = Path(args.out)
    records, lines, structure = [], [], []
    for label, tag, overrides, keep in VARIANTS:
        ds, wall = run_variant(tag, overrides, keep, out, args.page_only)
        records.append((label, ds))
        lines.append(row(label, ds, wall))
        print(lines[-1], flush=True)
        line = structure_row(label, ds)
        if line:
            structure.append(line)
    lodge = [f"{float(records[-1][1][f'apparent_viscosity_lodge_at_{g}']):.1f}" for g in GAPS]
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    plot(records, ROOT / "results" / "flow_bonds.png")
    page = PAGE.format(commit=commit, load=load, rows="\n".join(lines), lodge=" | ".join(lodge),
                       structure="\n".join(structure))
    (ROOT / "results" / "flow_bonds.md").write_text(page, encoding="utf-8")
    print(page)


PAGE = """### Lubricated squeeze flow at large strain: the bonded network (scene `squeeze_flow`, run.material = "bonds")

Regenerate: `PYTHONPATH=. python benchmarks/flow_report.py` (writes `results/flow_bonds.md`,
`results/flow_bonds.png`; commit {commit}, load average {load} at the end, 2-core CPU shared with
other runs, Taichi CPU f64). The gravity_flow Maxwell fluid (k = [2000, 20000] Pa,
μ = [80, 30] Pa·s as material moduli, η₀ = 110 Pa·s), a box 10 mm a side between
frictionless Hertz plane walls, the top one moving down at 2 mm/s (τ_i ε̇ ≤ 0.02) to h/h₀ = 0.4,
masses × 100. Volume term: K = 20 kPa on the nodal volumes of Delaunay tetrahedra of the
centres, rebuilt every 1 % Hencky strain (at the final rate), each particle's dilatation
carried, the material volume (the centres' hull dilated by the mean radius) held.

| set-up | particles | F h²/(3vV₀) at h/h₀ = 0.9 [Pa·s] | 0.7 | 0.5 | 0.4 | max \\|V/V₀ − 1\\| [%] | steps | ms/step | of it, rebuilds [ms/step] | of it, renewal [ms/step] | wall [s] |
|---|---|---|---|---|---|---|---|---|---|---|---|
{rows}
| exact: incompressible Newtonian | | 110 | 110 | 110 | 110 | 0 | | | | | |
| exact: Lodge (upper-convected Maxwell) | | {lodge} | | | | | | |

The renewed networks' structure at h/h₀ = 1 / 0.7 / 0.4: coordination 2B/N (intact bonds),
the bond-orientation tensor's ⟨m_z²⟩ (1/3 isotropic; the cubic lattice at rest 1/3 too, its
bonds along the axes), Σ|d|³ over its value at rest (with area-matched bonds the network's
viscous stress per strain rate scales with it) and the smallest centre distance over r_i + r_j:

| set-up | 2B/N | ⟨m_z²⟩ | Σ\\|d\\|³/Σ₀ | closest | bonds broken |
|---|---|---|---|---|---|
{structure}

V: Steiner's parallel body of the convex hull of the particle centres at their mean radius;
V₀ its value at rest. The must-show asks F h²/(3vV₀) within 5 % of η₀ (104.5–115.5 Pa·s) from
h/h₀ = 0.9 to 0.4 and V within 2 % of V₀. The flowing term holds the volume at every
resolution. Without a volume term the cubic network compacts (its lateral faces barely move).
With the tetrahedra of rest the term holds the centres' hull, not the material's volume, and
its tetrahedra flatten with the sample and stiffen it. F h²/(3vV₀) comes nearer η₀ as the
particles shrink, but is still above the 5 % band at h/h₀ = 0.4 at 10 particles a side, and
below it at 0.7 at 8 and 10. What is left comes, not separated, from the permanent bonds (their
lengths and orientations follow the accumulated strain; bonds that break and re-form with the
present neighbours are not done) or from the plate layers (their centres stay a radius from the
plates while the gap closes); at 6³ and h/h₀ = 0.4, masses × 1, × 10 and × 100 give 145,
140 and 159 Pa·s (the late force scatters by that much), K = 50 kPa gives 152 and rebuilds
every 0.2 % strain 159. The random packing, coarser and with its own bulk factor, lies further above η₀. The
rebuilds (scipy Delaunay on the host) are the largest share of the term's cost.

Bond renewal (`[renewal]`, tibpm/engine/terms/renewal.py; rows "renewal"): every rebuild
interval, on the host (scipy cKDTree), bonds past 10 % strain or beyond λ (r_i + r_j), λ = 1.2,
break, and every pair within λ (r_i + r_j) without a bond gets a stress-free one (reference
length and axis the present ones, law history zero); frictionless Hertz contacts between every
pair touching at 0.7 (r_i + r_j) (E = 100 kPa) keep pairs from passing through; Δt at 0.35 of
the estimate (at 0.7 the renewed runs went unstable late in the squeeze; cause not isolated).
It holds the volume (0.2 %) and no pair passes through (closest ≥ 0.6 (r_i + r_j)), but it does
not reach the 5 % band either: on the cubic lattice F h²/(3vV₀) is 5–16 % below η₀ while the
lattice holds (h/h₀ = 0.9), peaks 21–40 % above it where the lattice gives way to a disordered
renewed network (h/h₀ ≈ 0.7: the coordination dips, ⟨m_z²⟩ rises to 0.4) and settles 13–31 %
below η₀ once disordered (h/h₀ = 0.5–0.4), at about the coordination and Σ|d|³ of rest, with no
trend with the resolution: the bond law is the material's
moduli over the cubic lattice's factor (0.5, its axis-aligned bonds), and a disordered network
of as many bonds has a lower one, so the renewed network is too fluid. The factor is set by
the renewal distance: λ = 1.3 (6³) gives 2B/N 6.7, Σ|d|³ 1.5 × and 455, 167, 188 Pa·s at
h/h₀ = 0.7, 0.5, 0.4; λ = 1.23 gives 268 and 93 at 0.7 and 0.5 and went unstable. The random
packing, whose disorder renewal keeps (2B/N, ⟨m_z²⟩ and Σ|d|³ within 7 % of rest down to
h/h₀ = 0.7; at 0.4, with the sample 3 diameters thick and its surfaces' share grown, 2B/N 16 %
and Σ|d|³ 27 % lower), is the steadiest: 148 to 123 Pa·s against 137 to 185 with permanent
bonds, but it starts 25–35 %
above η₀ with permanent bonds too (its bulk factor, from a periodic packing, does not give the
open sample's viscosity at rest), so it is the start, not the drift, that misses there.
Contacts at the particle surfaces (reach 1, row "contacts at the surfaces") jam the touching
lattice's columns: 4.6 × η₀ at h/h₀ = 0.9 until they buckle, 50–75 % above it later; without contacts
(not in the table: 6³, renewal λ = 1.05 or 1.2) pairs pass through each other (closest
approach 0.01–0.4 (r_i + r_j)), the z-chains collapse and F h²/(3vV₀) falls to 10–45 Pa·s.
The renewal's host work costs under a tenth of a step's time here.
"""

if __name__ == "__main__":
    main()
