"""Large-amplitude oscillatory shear on the rheometer: G′, G″ and the odd harmonics I₃/I₁, I₅/I₁
against the strain amplitude γ₀ up to 1, for the cubic lattice and a random packing.

    python benchmarks/laos_report.py          # writes results/laos.{md,png}

Packaged ``oscillatory_shear`` scene (material 1, shear, mass-scaled quasi-static, inertia
corrected) at one frequency; the nonlinearity comes only from the bond kinematics (finite
rotations and stretches of the bonds; no bond breaks, no contact).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
COMMAND = "python benchmarks/laos_report.py"
AMPLITUDES = [1e-3, 3e-3, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0]
OMEGA = 19.4734                                   # rad/s, the middle of the default sweep
PACKINGS = {
    "cubic 4×4×6": ['packing.kind="cubic"', "packing.cells=[4, 4, 6]"],
    "random 5×5×6 d, φ = π/6, λ = 1.2": [
        'packing.kind="random"', "packing.box=[5.0e-3, 5.0e-3, 6.0e-3]",
        "packing.solid_fraction=0.5235987755982988", "packing.seed=0", "bonds.lambda=1.2"],
}


def one(packing, gamma0, work, safety=0.7):
    import xarray as xr

    from tibpm.engine import InstabilityError
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear as osc

    sc = load_scene("oscillatory_shear", [*PACKINGS[packing], f"run.omega=[{OMEGA}]",
                                          f"run.strain_amplitude={gamma0}",
                                          f"time.safety_factor={safety}"])
    try:
        ds = xr.open_dataset(osc.run(sc, work, progress=False, echo=None)).load()
    except InstabilityError as exc:
        if safety < 0.3:
            return {"failed": f"unstable at safety factor {safety}: {str(exc).split(';')[0]}"}
        return one(packing, gamma0, work, safety / 2)
    i = ds.sizes["sample"]
    keep = np.isfinite(ds.time.values[0])
    return {"storage": float(ds.storage_modulus[0]), "loss": float(ds.loss_modulus[0]),
            "i3": float(ds.harmonic_ratio_3[0]), "i5": float(ds.harmonic_ratio_5[0]),
            "beta": float(ds.micro_macro_factor), "particles": int(ds.attrs["particles"]),
            "time": ds.time.values[0][keep], "strain": ds.strain.values[0][keep],
            "stress": ds.stress.values[0][keep], "samples": i,
            "residual": float(ds.fit_residual[0]), "safety": safety}


def onset(gammas, rel):
    """γ₀ where |G′/G′_small − 1| first reaches 1 %, interpolated in log γ₀ (None: not
    reached)."""
    rel = np.abs(np.asarray(rel))
    for k in range(1, len(rel)):
        if rel[k] >= 0.01 > rel[k - 1]:
            a, b = np.log(gammas[k - 1]), np.log(gammas[k])
            f = (0.01 - rel[k - 1]) / (rel[k] - rel[k - 1])
            return float(np.exp(a + f * (b - a)))
    return None


def write(out, results, failures, wall):
    lines = ["# Large-amplitude oscillatory shear", "",
             f"Regenerate: `{COMMAND}` (repository root, venv active; writes this file and "
             f"`results/laos.png`; {wall:.0f} s here).", "",
             f"Packaged `oscillatory_shear` scene, material 1, shear, ω = {OMEGA} rad/s, 3 "
             "periods (1 skipped), mass-scaled and inertia-corrected as by default; only "
             "`run.strain_amplitude` γ₀ changes. G′, G″: the first harmonic over γ₀ (÷β, β "
             "from the small-strain elastic run); I₃/I₁, I₅/I₁: the stress's third and fifth "
             "harmonic intensities over the first (tibpm.analysis.harmonics). The nonlinearity "
             "is the bonds' geometry only (finite rotation and stretch; bonds never break).", ""]
    for packing, rows in results.items():
        g = np.array([r["gamma0"] for r in rows])
        gp = np.array([r["storage"] for r in rows])
        rel = gp / gp[0] - 1
        lines += [f"## {packing} ({rows[0]['particles']} particles, β = {rows[0]['beta']:.5f})",
                  "", "| γ₀ | G′/β [Pa] | G″/β [Pa] | G′/G′(γ₀ = 0.001) − 1 | I₃/I₁ | I₅/I₁ | "
                  "fit residual | safety factor |", "|---|---|---|---|---|---|---|---|"]
        for r, d in zip(rows, rel):
            lines.append(f"| {r['gamma0']:g} | {r['storage'] / r['beta']:.6g} | "
                         f"{r['loss'] / r['beta']:.6g} | {d:+.4%} | {r['i3']:.3e} | "
                         f"{r['i5']:.3e} | {r['residual']:.2e} | {r['safety']:g} |")
        on = onset(g, rel)
        lines += ["", "G′ departs 1 % from its small-strain value at γ₀ ≈ "
                  + (f"{on:.3g} (interpolated in log γ₀)." if on else
                     f"— not within γ₀ ≤ {g.max():g}."), ""]
        for r in failures.get(packing, []):
            lines += [f"γ₀ = {r['gamma0']:g}: no result, {r['failed']} (the time step "
                      "halved from 0.7 down to the safety factor named; the cause was not "
                      "analysed here).", ""]
    (out / "laos.md").write_text("\n".join(lines), encoding="utf-8")


def plot(out, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.4))
    for ax, (packing, rows) in zip(np.atleast_1d(axes), results.items()):
        for r in rows:
            if r["gamma0"] not in (0.01, 0.2, 0.5, 1.0):
                continue
            last = r["time"] >= r["time"][-1] - 2 * np.pi / OMEGA
            ax.plot(r["strain"][last] / r["gamma0"],
                    r["stress"][last] / np.abs(r["stress"][last]).max(),
                    label=f"γ₀ = {r['gamma0']:g}")
        ax.set_xlabel("γ/γ₀")
        ax.set_ylabel("σ/σ_max")
        ax.set_title(f"Lissajous, last period: {packing}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "laos.png", dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results"))
    ap.add_argument("--work", default=str(ROOT / "out" / "laos"))
    args = ap.parse_args(argv)
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results, failures = {}, {}
    for k, packing in enumerate(PACKINGS):
        rows = []
        for n, g in enumerate(AMPLITUDES):
            r = one(packing, g, Path(args.work) / f"p{k}_{n}")
            r["gamma0"] = g
            if "failed" in r:
                failures.setdefault(packing, []).append(r)
                print(f"{packing}: γ₀ = {g:g}: {r['failed']}", file=sys.stderr, flush=True)
                continue
            rows.append(r)
            print(f"{packing}: γ₀ = {g:g}: G′/β = {r['storage'] / r['beta']:.6g}, "
                  f"I₃/I₁ = {r['i3']:.3e}", file=sys.stderr, flush=True)
        results[packing] = rows
    write(out, results, failures, time.perf_counter() - t0)
    plot(out, results)
    print(f"wrote {out / 'laos.md'} and {out / 'laos.png'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
