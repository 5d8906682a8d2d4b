"""Regenerate results/flow_material1.md and results/flow_material1.png: lubricated squeeze of
material 1 (scenes/squeeze_flow_material1.toml: material moduli, the flowing nodal-volume term
at ν = 0.49, h₀ = 7.5 mm, v = 0.012 m/s). Small strain: the plate stress σ = F h/V₀ against the
exact 3 ∫ G(t − s) ε̇ ds up to 3 % strain at three resolutions with their run times; large
strain: σ beside the multi-mode Lodge prediction of the same history to h/h₀ = 0.5.

    PYTHONPATH=. python benchmarks/squeeze_material1_report.py [--out DIR] [--page-only]
                                                                (repository root)

Runs on Taichi's CPU arch, f64, in one process; prints the load average with the timings.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "squeeze_flow_material1.toml"
H0 = 7.5e-3
#: engineering strain from which the small-strain deviation is taken (the plate's start sends
#: a compression wave that the first samples carry)
FROM_STRAIN = 0.005
SMALL_STRAIN = 0.03
#: the gap ratios of the large-strain table, and the half-width in h/h₀ of the samples whose
#: mean and standard deviation it gives (the rebuilds of the tetrahedra kick the stress)
GAPS = (0.97, 0.9, 0.8, 0.7, 0.6, 0.5)
SPREAD = 0.01


def cubic(n: int) -> list[str]:
    """Overrides of a cubic lattice n a side filling the 7.5 mm cube."""
    return [f"packing.cells=[{n}, {n}, {n}]", f"packing.radius={H0 / (2 * n)!r}"]


#: (label, tag, overrides): the small-strain runs (to 3 %, the tetrahedra of rest: no rebuild
#: inside 3 %) and the large-strain ones (to h/h₀ = 0.5, the flowing term)
SMALL = tuple((f"cubic {n}³", f"small{n}", cubic(n) + [f"run.final_gap_ratio={1 - SMALL_STRAIN}",
                                                     "run.retessellate_strain=0"])
              for n in (4, 8, 12))
#: masses × 100 (Δt × 10): the inertia of the lateral flow, ρ S ε̇² R², is 0.1 % of the stress
LARGE = (("cubic 6³", "large6", cubic(6) + ["run.mass_scaling=100"]),
         ("cubic 8³", "large8", ["run.mass_scaling=100"]),
         ("cubic 8³ at the real density (the scene file as it is)", "large8_real", []))


def bonded_sample(scene) -> tuple[float, float]:
    """(A₀ m², r m): the plate area the packing's columns carry (the box the spheres fill in
    x–y: each column of the cubic lattice (2r)²) and the radius; the bonded height is the gap
    less 2r (the plate layers' centres stay a radius from the plates)."""
    from tibpm.scenes.build import make_packing

    x, r, _ = make_packing(scene)
    side = (x + r[:, None]).max(axis=0) - (x - r[:, None]).min(axis=0)
    return float(side[0] * side[1]), float(np.mean(r))


def run_variant(tag, overrides, out: Path, page_only: bool, reuse: bool = False):
    """(record, (A₀ m², r m), wall time s, scene) of the scene file with ``overrides``."""
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import load_scene

    folder = out / tag
    scene = load_scene(str(SCENE), overrides)
    done = (folder / "wall_time").exists() and (folder / f"{scene.name}.nc").exists()
    if not (page_only or (reuse and done)):
        t0 = time.perf_counter()
        RUNNERS[scene.runner].run(scene, folder, progress=False)
        (folder / "wall_time").write_text(f"{time.perf_counter() - t0}\n")
    ds = xr.open_dataset(folder / f"{scene.name}.nc").load()
    return ds, bonded_sample(scene), float((folder / "wall_time").read_text()), scene


def stresses(ds, sample, scene, bonded: bool = True):
    """(strain ε = v t/H₀, σ = F H/(A₀ H₀) measured, σ linear 3∫Gε̇, σ Lodge; Pa) along the
    record, H the bonded height h − 2r (``bonded`` False: the gap h, the continuum's height)."""
    from tibpm.mechanics import squeeze_theory as sq
    from tibpm.scenes.squeeze_flow import material_moduli

    area, r = sample
    k, mu, k_e = material_moduli(scene)
    t = ds.time.values
    v, cut = ds.attrs["plate_speed_m_s"], 2 * r if bonded else 0.0
    height, height0 = ds.gap.values - cut, ds.attrs["initial_gap_m"] - cut
    sigma = sq.plate_stress(ds.plate_force.values, area * height0, height)
    return (v * t / height0, sigma, sq.linear_stress(k, mu, k_e, height0, v, t),
            sq.lodge_stress(k, mu, k_e, height0, v, t))


def deviation(ds, sample, scene, bonded=True):
    """(strain, σ/σ_linear − 1, largest |σ/σ_linear − 1| from FROM_STRAIN to 3 %)."""
    strain, sigma, linear, _ = stresses(ds, sample, scene, bonded)
    with np.errstate(invalid="ignore"):
        rel = sigma / linear - 1.0   # 0/0 at t = 0
    window = (strain >= FROM_STRAIN - 1e-12) & (strain <= SMALL_STRAIN + 1e-9)
    return strain, rel, float(np.max(np.abs(rel[window])))


def elastic_bulk(ds, sample, scene, bulk: float):
    """σ_K/(3∫Gε̇ ds) − 1 along the record: the exact small-strain answer of the material with
    the elastic bulk ``bulk`` (Pa) beside G(t) and the cubic lattice's own bulk 2G/3."""
    from tibpm.mechanics import squeeze_theory as sq
    from tibpm.scenes.squeeze_flow import material_moduli

    k, mu, k_e = material_moduli(scene)
    t, v = ds.time.values, ds.attrs["plate_speed_m_s"]
    height0 = ds.attrs["initial_gap_m"] - 2 * sample[1]
    with np.errstate(invalid="ignore"):
        return (sq.linear_stress_elastic_bulk(k, mu, k_e, bulk, height0, v, t)
                / sq.linear_stress(k, mu, k_e, height0, v, t) - 1.0)


def small_row(label, ds, sample, wall, scene) -> tuple[str, float]:
    strain, rel, worst = deviation(ds, sample, scene)
    points = (FROM_STRAIN, 0.01, 0.02, 0.03)
    at = [float(np.interp(e, strain[1:], rel[1:])) for e in points]
    gap_worst = deviation(ds, sample, scene, bonded=False)[2]
    a = ds.attrs
    n = scene["packing"]["cells"][0]
    bulk = a["volumetric_bulk_modulus"]
    cont = elastic_bulk(ds, sample, scene, bulk)
    affine = elastic_bulk(ds, sample, scene, bulk * (1 - 1 / n) ** 2)
    pick = [float(np.interp(e, strain[1:], c[1:])) for c in (cont, affine) for e in points[::3]]
    window = (strain >= FROM_STRAIN - 1e-12) & (strain <= SMALL_STRAIN + 1e-9)
    rest = float(np.max(np.abs((1 + rel[window]) / (1 + affine[window]) - 1)))
    return (f"| {label} | {a['particles']} | {a['steps']} | {a['time_step_s']:.3g} | {bulk:.4g} | "
            + " | ".join(f"{100 * x:+.2f}" for x in at)
            + f" | **{100 * worst:.2f}** | {100 * gap_worst:.1f} | "
            + " / ".join(f"{100 * x:+.2f}" for x in pick[:2]) + " | "
            + " / ".join(f"{100 * x:+.2f}" for x in pick[2:])
            + f" | {100 * rest:.2f} | {wall:.0f} |"), worst


def large_rows(ds, sample, scene) -> list[str]:
    strain, sigma, linear, lodge = stresses(ds, sample, scene)
    ratio = ds.gap.values / ds.attrs["initial_gap_m"]
    v_rel = ds.volume.values / ds.attrs["initial_volume_m3"] - 1.0
    rows = []
    for g in GAPS:
        if ratio[-1] > g + 1e-9:
            continue
        pick = [float(np.interp(-g, -ratio, y)) for y in (sigma, linear, lodge, v_rel, strain)]
        near = np.abs(ratio - g) <= SPREAD   # the measured stress: its mean and scatter there
        mean, scatter = float(np.mean(sigma[near])), float(np.std(sigma[near]))
        rows.append(f"| {g:g} | {pick[4]:.3f} | {mean:.0f} ± {scatter:.0f} | {pick[1]:.0f} | "
                    f"{pick[2]:.0f} | {mean / pick[2]:.3f} | {pick[2] / pick[1]:.3f} | "
                    f"{100 * pick[3]:+.2f} |")
    return rows


def plot(small, large, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9.5, 3.8))
    for label, (ds, sample, _, scene) in small:
        strain, rel, _ = deviation(ds, sample, scene)
        a.plot(100 * strain[1:], 100 * rel[1:], label=label)
    a.axhspan(-2, 2, color="0.9", zorder=0, label="±2 %")
    a.axvline(100 * FROM_STRAIN, color="k", lw=0.6, ls=":")
    a.set(xlabel="strain ε = v t/H₀ [%]", ylabel="σ/(3∫G ε̇ ds) − 1 [%]",
          ylim=(-8, 8))
    a.legend(fontsize=7)
    for i, (label, (ds, sample, _, scene)) in enumerate(large):
        strain, sigma, linear, lodge = stresses(ds, sample, scene)
        ratio = ds.gap.values / ds.attrs["initial_gap_m"]
        b.plot(ratio, sigma / 1e3, lw=0.8, label=f"measured, {label}")
        if i == len(large) - 1:
            b.plot(ratio, lodge / 1e3, "k--", label="Lodge (exact)")
            b.plot(ratio, linear / 1e3, "k:", label="linear 3∫G ε̇ ds")
    b.set(xlabel="h/h₀", ylabel="plate stress F H/(A₀H₀) [kPa]", xlim=(1.0, 0.5))
    b.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(ROOT / "out" / "squeeze_material1_report"))
    parser.add_argument("--page-only", action="store_true", help="read the records back")
    parser.add_argument("--reuse", action="store_true", help="run only what --out lacks")
    args = parser.parse_args()
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out = Path(args.out)
    small, large, small_lines, large_lines = [], [], [], []
    for label, tag, overrides in SMALL:
        got = run_variant(tag, overrides, out, args.page_only, args.reuse)
        small.append((label, got))
        small_lines.append(small_row(label, *got)[0])
        print(small_lines[-1], flush=True)
    for label, tag, overrides in LARGE:
        got = run_variant(tag, overrides, out, args.page_only, args.reuse)
        large.append((label, got))
        ds, sample, wall, scene = got
        large_lines.append(f"\n{label}: {ds.attrs['particles']} particles, {ds.attrs['steps']} "
                           f"steps, {wall:.0f} s wall, {ds.attrs.get('tetrahedra_rebuilds', 0)} "
                           "rebuilds of the tetrahedra\n\n" + LARGE_HEAD
                           + "\n".join(large_rows(ds, sample, scene)))
        print(large_lines[-1], flush=True)
    load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    plot(small, large, ROOT / "results" / "flow_material1.png")
    page = PAGE.format(commit=commit, load=load, small="\n".join(small_lines),
                       large="\n".join(large_lines))
    (ROOT / "results" / "flow_material1.md").write_text(page, encoding="utf-8")
    print(page)


LARGE_HEAD = ("| h/h₀ | strain (H₀ − H)/H₀ | σ measured, mean ± sd over h/h₀ ± 0.01 [Pa] | linear 3∫Gε̇ [Pa] | Lodge [Pa] | "
              "measured/Lodge | Lodge/linear | V/V₀ − 1 [%] |\n|---|---|---|---|---|---|---|---|\n")

PAGE = """### Lubricated squeeze of material 1 (`scenes/squeeze_flow_material1.toml`)

Regenerate: `PYTHONPATH=. python benchmarks/squeeze_material1_report.py` (writes
`results/flow_material1.md`, `results/flow_material1.png`; commit {commit}, load average {load}
at the end, 2-core CPU shared with other runs, Taichi CPU f64; wall times are of that machine).
Material 1 as material moduli (k = [3067, 13890, 3.98e6, 4065.6] Pa, μ = [3711, 108.7, 63.1,
373.4] Pa·s, k_e = 7422.8 Pa), a cube h₀ = 7.5 mm of a cubic lattice (area-matched bonds,
α = 1) between frictionless Hertz plates (E = 1 GPa), the top one moving down at v = 0.012 m/s
(the seed's extrusion rate), real density. Volume term: the nodal one, K from ν = 0.49 of the
periodic bulk against |G*_law| at `run.volumetric_reference_omega` = 335 rad/s = 2π/18.75 ms
(the 3 % window): K = 1.83 MPa, so ν ≥ 0.49 at every ω below it (against |G*| at v/h₀ = 1.6
rad/s, the scene's default rule, K would be 0.50 MPa and the material's exact answer 1.3–2.2 %
below 3∫Gε̇ ds from 0.5 to 3 %).

**Read-out.** σ = F H/(A₀ H₀): the top plate's force over the present cross-section of an
incompressible sample, A₀ the plate area the lattice's columns carry (the box the spheres fill,
(2r)² a column), H = h − 2r the bonded height (the plate layers' centres stay a radius from the
plates; the spheres are rigid), ε = v t/H₀. At ν = 0.49 the volume changes by (1 − 2ν)ε, 0.06 %
at 3 %, which A = A₀H₀/H leaves out. The exact answer is σ = 3∫G(t − s)ε̇ ds, G(t) = k_e + Σk_i
e^{{−t/τ_i}} (`tibpm.mechanics.squeeze_theory.linear_stress`). Taking the gap h as the height
instead puts the lattice 1/(n − 1) stiff (column "gap as height").

Small strain (to h/h₀ = 0.97, the tetrahedra of rest): σ/(3∫Gε̇ ds) − 1 at 0.5, 1, 2, 3 %
strain and its largest magnitude from 0.5 % to 3 % (the must-show: within 2 %); beside it the
exact answer of an elastic K beside G(t) (`linear_stress_elastic_bulk`, the lattice's own bulk
2G/3) as the continuum has it and as the lattice has it under an affine strain (the term tiles
the centres' hull, (1 − 1/n)² of the columns' area: K(1 − 1/n)²), and the measured stress over
the latter:

| packing | particles | steps | Δt [s] | K [Pa] | 0.5 % | 1 % | 2 % | 3 % | max 0.5–3 % [%] | gap as height, max [%] | exact at K, continuum, 0.5 / 3 % | exact at K(1 − 1/n)², 0.5 / 3 % | measured / that − 1, max [%] | wall [s] |
|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|
{small}

The plate stress is within 2 % of 3∫Gε̇ ds from 0.5 % to 3 % strain at 12³ (1.87 %), not at 8³
(2.61 %) or 4³ (4.98 %). Of it, the elastic K leaves 0.4–0.7 % (ν < ½ at the window's time
scales; the material's own answer), the term's share of the lattice's columns a few tenths more
at these n, and the rest (last column but one) falls as 1/n (n × it = 15.4, 15.7, 16.8): the
free faces' non-affine relaxation (the term's force on a face particle is its share of the
hull's face, which the edges' particles have half and a quarter of, so the faces bulge) with the
plates' Hertz overlap (0.4 % of it at 4³: E = 10 GPa gives −6.15 % there against −6.5 % at 1 GPa
with K = 0.50 MPa). Below 0.5 % the plate's start at full speed sends a compression wave that the
first samples carry (about −30 % at the first sample, 0.02 % strain; with masses × 100 it rings
to 1.5 % strain, so these rows run at the real density). The flowing term (tetrahedra rebuilt
every 1 % Hencky strain) shifts the small-strain stress at each rebuild: at 8³ by +0.3 points
with a one-sample spike of up to 2.8 (at 4³ with K = 0.50 MPa by +2.5, spike 7): its rule holds
the material volume V₀ at every rebuild (Σv₀ = V₀ − the present shell), which a compressible
sample does not keep; the small-strain rows use the tetrahedra of rest.

Large strain: σ beside the multi-mode Lodge (upper-convected Maxwell, neo-Hookean k_e) fluid of
the same history (`lodge_stress`, with H₀), reported, not bounded; the flowing term, masses × 100
(Δt × 10; the lateral flow's inertia ρSε̇²R² is 0.1 % of the stress), and the scene file as it
is at the real density. V: the centres' hull
dilated by r (Steiner), against its value at rest.
{large}

The measured stress stays below the Lodge fluid's at every strain and parts from it as the
strain grows: 1–3 % below at 3 % strain, 6 % at h/h₀ = 0.9, 9–10 % at 0.8, 13–15 % at 0.7,
18–26 % at 0.6 and a third at 0.5; the two resolutions agree within 2 points to h/h₀ = 0.7, so
the difference is the model's, not the lattice size's. The Lodge stress rises above the linear one (× 1.34 at h/h₀ = 0.5 on
H₀ = 6.6 mm): the slowest arm's Weissenberg number λ₁ε̇ is 1.9 at the start and grows as h
falls, so its τ_rr grows faster than it relaxes (upper-convected stretching). The bonded lattice
stays below even the linear prediction, 1–4 % to h/h₀ = 0.8 (the small-strain deficit above)
and 3–17 % from 0.7 to 0.5: its permanent Maxwell bonds are
linear in their change of length, with no stretching of the stress they hold, and the bonds
keep the memory of all the strain (the network's bonds shorten along z and lengthen in x–y
without renewal); which of the two gives how much was not separated. The volume is held
within 0.75 % of V₀ throughout (the flowing term). The ± is the standard deviation over the
window, the stress's own rise across it included (150–300 Pa); the rebuilds' kicks at masses ×
100 add to it towards the end (± 1.8 kPa at h/h₀ = 0.5, against ± 0.4 kPa at the real density).
The scene file as it is (real density, 254k steps) agrees with masses × 100 within 1.5 points
of measured/Lodge to h/h₀ = 0.6, and runs in about 5 minutes here.
"""

if __name__ == "__main__":
    main()
