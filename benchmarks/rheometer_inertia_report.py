"""The rheometer at the real density (``run.mass_scaling = false``) through its first resonance:
simulated apparent modulus against the standing-wave and exact-lattice predictions.

    python benchmarks/rheometer_inertia_report.py     # writes results/rheometer_inertia.{md,png}

Packaged ``oscillatory_shear`` scene on a cubic 3×3×N slab, a lossy generalized Maxwell law
(k_e = 10 kPa, one arm 3 kPa with τ = 1 ms), real density 1000 kg/m³, 20 periods per frequency
(12 skipped), shear and compression; ω from 0.2 to 1.3 × the predicted first resonance.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "python benchmarks/rheometer_inertia_report.py"
LAW = {"k": [3000.0], "mu": [3.0], "k_e": 1.0e4}
FRACTIONS = [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.97, 1.0, 1.03, 1.1, 1.3]


def scene(mode, layers, omegas=(1.0,)):
    from tibpm.scenes.loader import load_scene

    law = "; ".join(f"law.{k}={v!r}" for k, v in LAW.items())
    return load_scene("oscillatory_shear", [
        f"packing.cells=[3, 3, {layers}]", 'law.name="maxwell"', *law.split("; "),
        f'run.mode="{mode}"', "run.mass_scaling=false", "run.periods=20.0",
        "run.skip_periods=12.0", f"run.omega={[float(w) for w in omegas]!r}"])


def predicted_resonance(mode, layers):
    """ω (rad/s) of the largest |G*_wave| (tibpm.mechanics.layer_wave.first_resonance) with the
    analytic cubic β."""
    from tibpm.mechanics.layer_wave import first_resonance
    from tibpm.mechanics.micro_macro import cubic_bulk_factors, cubic_slab_beta
    from tibpm.analysis.viscoelastic import complex_modulus
    from tibpm.scenes import oscillatory_shear as osc

    system, h, area = osc.build_slab(scene(mode, layers))
    key = "shear_factor" if mode == "shear" else "uniaxial_strain_factor"
    return first_resonance(lambda w: complex_modulus("maxwell", LAW, w),
                           system.mass.sum() / np.prod(system.box_size), h, area,
                           system.mass[system.group == 0].sum(),
                           float(cubic_slab_beta(layers, 1.0, mode)), cubic_bulk_factors()[key])


def measure(mode, layers, work):
    import xarray as xr

    from tibpm.mechanics.layer_wave import resonance_frequency
    from tibpm.scenes import oscillatory_shear as osc

    w1 = predicted_resonance(mode, layers)
    omegas = np.array(FRACTIONS) * w1
    t0 = time.perf_counter()
    ds = xr.open_dataset(osc.run(scene(mode, layers, omegas), Path(work) / mode,
                                 progress=False, echo=None)).load()
    wall = time.perf_counter() - t0
    get = lambda name: ds[f"storage_modulus{name}"].values + 1j * ds[f"loss_modulus{name}"].values
    sim, wave, lattice = get(""), get("_wave"), get("_lattice")
    near = slice(FRACTIONS.index(0.97), FRACTIONS.index(1.03) + 1)
    res = [resonance_frequency(omegas[near], g[near]) for g in (sim, wave, lattice)]
    return {"w1": w1, "omegas": omegas, "sim": sim, "wave": wave, "lattice": lattice,
            "resonance": res, "wall": wall, "beta": float(ds.micro_macro_factor),
            "steps": int(ds.steps.sum())}


def write(out, layers, runs, wall):
    from tibpm.mechanics.layer_wave import dispersion_bound

    lines = ["# The rheometer at the real density, through the first resonance", "",
             f"Regenerate: `{COMMAND}` (repository root, venv active; writes this file and "
             f"`results/rheometer_inertia.png`; {wall:.0f} s here).", "",
             f"Cubic 3×3×{layers} slab (H = {layers - 1} spacings), `run.mass_scaling = false` "
             "(real density 1000 kg/m³, no inertia correction), generalized Maxwell law k_e = "
             "10 kPa plus one arm 3 kPa, τ = 1 ms; 20 periods per frequency, 12 skipped. G*_sim "
             "= σ_top/(u₀/H) fitted; G*_wave: the continuum standing wave with the bulk factor, "
             "the slab's boundary layer as an effective thickness and the plate-side mass "
             "(tibpm.mechanics.layer_wave); G*_lattice: the exact linear response of the same "
             "particles (tibpm.mechanics.network_solver). ω₁: the predicted first resonance "
             "(largest |G*_wave|); resonance ω_r: root of Re(1/G*) from the three frequencies "
             "0.97, 1, 1.03 ω₁.", ""]
    for mode, r in runs.items():
        lines += [f"## {mode}", "", f"ω₁ = {r['w1']:.2f} rad/s; measured β = {r['beta']:.6f}; "
                  f"{r['steps']} steps, {r['wall']:.0f} s.", "",
                  "| ω/ω₁ | ω [rad/s] | G′_sim [Pa] | G″_sim [Pa] | G′_wave [Pa] | G″_wave [Pa] | "
                  "\\|sim − wave\\|/\\|wave\\| | \\|sim − lattice\\|/\\|lattice\\| |",
                  "|---|---|---|---|---|---|---|---|"]
        for f, w, s, wv, lt in zip(FRACTIONS, r["omegas"], r["sim"], r["wave"], r["lattice"]):
            lines.append(f"| {f:g} | {w:.1f} | {s.real:.5g} | {s.imag:.5g} | {wv.real:.5g} | "
                         f"{wv.imag:.5g} | {abs(s - wv) / abs(wv):.3%} | "
                         f"{abs(s - lt) / abs(lt):.3%} |")
        low = np.array(FRACTIONS) <= 0.8
        e_w = np.abs(r["sim"] - r["wave"]) / np.abs(r["wave"])
        e_l = np.abs(r["sim"] - r["lattice"]) / np.abs(r["lattice"])
        rs, rw, rl = r["resonance"]
        lines += ["", f"Up to 0.8 ω₁ the simulation is within {e_w[low].max():.2%} of the wave "
                  f"solution and {e_l[low].max():.2%} of the lattice; over the whole sweep "
                  f"within {e_l.max():.2%} of the lattice. Resonance ω_r: simulated "
                  f"{rs:.2f} rad/s, wave {rw:.2f} ({rs / rw - 1:+.3%}), lattice {rl:.2f} "
                  f"({rs / rl - 1:+.3%}).", ""]
    lines += ["## Lattice dispersion", "",
              "A simple cubic lattice of spacing L carries a wave of frequency ω with a "
              "wavenumber larger than the continuum's by a relative (kL)²/24 (ω = (2c/L) "
              "sin(kL/2)) for a chain of springs, as in compression; in shear the lattice also "
              "couples the wave to the particles' rotations, which changes the (kL)² coefficient "
              "(not derived here: the shear table shows the net effect, smaller than in "
              "compression). The continuum prediction does not correct it; at ω/ω₁ it is "
              + ", ".join(f"{dispersion_bound(f, layers - 1):.3%} at {f:g}"
                          for f in (0.5, 0.8, 1.0))
              + f" for H = {layers - 1} L (`tibpm.mechanics.layer_wave.dispersion_bound`), "
              "which moves ω₁ by the same fraction and G*_wave by that times "
              "|d ln(kH cot kH)/d ln(kH)| (large near the zero of G*_wave at ω ≈ ω₁/2 and near "
              "the resonance). The lattice prediction includes it exactly.", ""]
    (out / "rheometer_inertia.md").write_text("\n".join(lines), encoding="utf-8")


def plot(out, runs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(runs), figsize=(5.2 * len(runs), 4.2))
    for ax, (mode, r) in zip(np.atleast_1d(axes), runs.items()):
        ax.plot(r["omegas"] / r["w1"], np.abs(r["sim"]), "o", label="|G*| simulated")
        ax.plot(r["omegas"] / r["w1"], np.abs(r["wave"]), "-", label="|G*| wave (at the runs' ω)")
        ax.plot(r["omegas"] / r["w1"], np.abs(r["lattice"]), "x", label="|G*| lattice")
        ax.set_yscale("log")
        ax.set_xlabel("ω / ω₁")
        ax.set_ylabel("|σ_top/(u₀/H)| [Pa]")
        ax.set_title(f"{mode}, real density")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "rheometer_inertia.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--layers", type=int, default=16)
    ap.add_argument("--out", default=str(ROOT / "results"))
    ap.add_argument("--work", default=str(ROOT / "out" / "rheometer_inertia"))
    args = ap.parse_args(argv)
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    runs = {mode: measure(mode, args.layers, args.work) for mode in ("shear", "compression")}
    write(out, args.layers, runs, time.perf_counter() - t0)
    plot(out, runs)
    print(f"wrote {out / 'rheometer_inertia.md'} and {out / 'rheometer_inertia.png'}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
