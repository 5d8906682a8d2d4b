"""Regenerate results/calibration.md and results/calibration.png (issue 5).

    python benchmarks/calibration_report.py [--out results/calibration.md] [--png results/calibration.png]

Pure numpy/scipy/matplotlib; no Taichi. Everything is computed from material 1 of the seed
(generalized Maxwell, physics.md) and the seed's Burgers sub-range table.
"""

from __future__ import annotations

import argparse
import re
import os
import platform
import statistics
import sys
import time

import numpy as np
import scipy

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from tibpm.analysis import viscoelastic as ve  # noqa: E402
from tibpm.analysis.fit_arms import fit_burgers, fit_maxwell  # noqa: E402
from tibpm.analysis.fit_common import residuals, rmsd_pct  # noqa: E402
from tibpm.analysis.frequency_fit import fit_ranges, select_range  # noqa: E402

M1 = ve.MATERIAL_1
W_LO, W_HI = 0.6, 632.4


def material1(n: int):
    w = np.geomspace(W_LO, W_HI, n)
    gp, gpp = ve.moduli("maxwell", M1, w)
    return w, gp, gpp


def noisy(gp, gpp, seed, level=0.02):
    rng = np.random.default_rng(seed)
    return (gp * (1 + level * rng.standard_normal(gp.size)),
            gpp * (1 + level * rng.standard_normal(gpp.size)))


def g(x: float) -> str:
    return f"{x:.4g}"


def timed(fn, *a, repeat=5, **kw):
    ts, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn(*a, **kw)
        ts.append(time.perf_counter() - t0)
    return res, statistics.median(ts), max(ts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "results")
    ap.add_argument("--out", default=os.path.join(here, "calibration.md"))
    ap.add_argument("--png", default=os.path.join(here, "calibration.png"))
    args = ap.parse_args(argv)
    L: list[str] = []
    L.append("# Calibration of viscoelastic laws (issue 5)")
    L.append("")
    L.append("Regenerate with `python benchmarks/calibration_report.py` (no Taichi). Data are "
             "material 1's generalized Maxwell curve (physics.md) at log-spaced ω over "
             f"{W_LO}–{W_HI} rad/s; RMSD is sqrt(mean((model/data − 1)²)) in %, for G′, G″ and both. "
             "Fits: `tibpm.analysis.frequency_fit` (variable projection: NNLS for k_i, k_e at fixed τ_i, "
             "least squares in log τ_i, multi-start; Burgers as its exact 2-arm Maxwell equivalent "
             "with a full grid over the two log τ).")
    L.append("")

    # ---------------------------------------------------------------- material 1, N arms
    w, gp, gpp = material1(20)
    L.append("## 1. Generalized Maxwell on material 1 (20 points, no noise)")
    L.append("")
    L.append("| arms | RMSD G′ % | RMSD G″ % | RMSD % | μ′(10) Pa·s | Σμ Pa·s | k_e Pa | time s |")
    L.append("|---:|---:|---:|---:|---:|---:|---:|---:|")
    fits = {}
    for n in (1, 2, 3, 4, 5, 6, "auto"):
        res, t, _ = timed(fit_maxwell, w, gp, gpp, arms=n, repeat=1)
        fits[n] = res
        lab = f"auto → {res.arms}" if n == "auto" else str(n)
        L.append(f"| {lab} | {res.rmsd_storage_pct:.3g} | {res.rmsd_loss_pct:.3g} | {res.rmsd_pct:.3g} "
                 f"| {float(res.dynamic_viscosity(10.0)):.2f} | {res.zero_shear_viscosity:.1f} "
                 f"| {res.params['k_e']:.1f} | {t:.3f} |")
    L.append("")
    L.append(f"Reference: μ′(10) = {float(ve.dynamic_viscosity('maxwell', M1, 10.0)):.2f} Pa·s "
             f"(seed 399), Σμ = {ve.zero_shear_viscosity('maxwell', M1):.1f} Pa·s (seed 4256). "
             "The seed's own 4-arm fits of measured data had RMSD 4–10 % (materials 1–4).")
    L.append("")
    r4 = fits[4]
    L.append("4-arm parameters recovered (slowest arm first), with the flags the fit raises:")
    L.append("")
    L.append("| arm | k Pa | μ Pa·s | τ s | flags |")
    L.append("|---:|---:|---:|---:|---|")
    for i, (k, mu) in enumerate(zip(r4.params["k"], r4.params["mu"])):
        L.append(f"| {i + 1} | {g(k)} | {g(mu)} | {g(mu / k)} | {', '.join(r4.arm_flags[i]) or '–'} |")
    L.append(f"| k_e | {g(r4.params['k_e'])} | | | |")
    L.append("")
    L.append("Material 1: k = [3067, 1.389e4, 3.98e6, 4065.6] Pa, μ = [3711, 108.7, 63.1, 373.4] Pa·s, "
             "k_e = 7422.8 Pa. The τ = 1.6e-5 s arm is a dashpot over the data (ωτ ≤ 0.01): "
             "its μ is determined, its k only through a tiny G′ contribution; with noise its k "
             "is undetermined and the fit flags it.")
    L.append("")

    # ---------------------------------------------------------------- Burgers sub-ranges
    wd, gpd, gppd = material1(200)
    full = fit_burgers(wd, gpd, gppd)
    ranges = [(s["omega_min"], s["omega_max"]) for s in ve.BURGERS_SETS]
    subs = fit_ranges(wd, gpd, gppd, "burgers", ranges)
    full20 = fit_burgers(w, gp, gpp)
    L.append("## 2. Burgers over the whole range and the seed's five sub-ranges")
    L.append("")
    L.append("200 log-spaced points (about 32 per sub-range: 20 points leave 3–4 per sub-range, "
             "below the 4 parameters the fitter requires). Ours / the seed's; the last column is "
             "the RMSD of the seed's set against material 1's curve in the same range.")
    L.append("")
    L.append("| ω range rad/s | pts | μ_m Pa·s | μ_k Pa·s | k_m Pa | k_k Pa | RMSD G′/G″ % | seed set RMSD G′/G″ % |")
    L.append("|---|---:|---|---|---|---|---|---|")
    L.append(f"| all {W_LO}–{W_HI} | {full.n_points} | {g(full.params['mu_m'])} | "
             f"{g(full.params['mu_k'])} | {g(full.params['k_m'])} | {g(full.params['k_k'])} | "
             f"{full.rmsd_storage_pct:.3g} / {full.rmsd_loss_pct:.3g} | – |")
    for r, s in zip(subs, ve.BURGERS_SETS):
        p, q = r.params, s["params"]
        sel = select_range(wd, s["omega_min"], s["omega_max"])
        rs = rmsd_pct(residuals("burgers", q, wd[sel], gpd[sel], gppd[sel]))
        L.append(f"| {s['omega_min']}–{s['omega_max']} | {r.n_points} | {g(p['mu_m'])} / {g(q['mu_m'])} "
                 f"| {g(p['mu_k'])} / {g(q['mu_k'])} | {g(p['k_m'])} / {g(q['k_m'])} "
                 f"| {g(p['k_k'])} / {g(q['k_k'])} | {r.rmsd_storage_pct:.2f} / {r.rmsd_loss_pct:.2f} "
                 f"| {rs[0]:.2f} / {rs[1]:.2f} |")
    L.append("")
    L.append(f"μ_m and μ_k fall and k_m rises with ω, as in the seed's table; every sub-range fit "
             f"is within {max(r.rmsd_pct for r in subs):.2g} % RMSD while one set over the whole "
             f"range has {full.rmsd_pct:.3g} % (20 points: {full20.rmsd_pct:.3g} %). The seed's "
             "sets lie within about 6 % RMSD of material 1's curve in their ranges (physics.md: "
             "about 10 %); they were fitted to measured data, not to this curve.")
    L.append("")

    # ---------------------------------------------------------------- noise
    L.append("## 3. Noise robustness (2 % multiplicative Gaussian noise on G′ and G″, 20 points)")
    L.append("")
    L.append("| seed | μ′(10) Pa·s | dev. from 399 % | Σμ Pa·s | RMSD % (4 arms) | auto arms |")
    L.append("|---:|---:|---:|---:|---:|---:|")
    mus, etas, devs = [], [], []
    for seed in range(10):
        a, b = noisy(gp, gpp, seed)
        r = fit_maxwell(w, a, b, arms=4)
        ra = fit_maxwell(w, a, b, arms="auto")
        m10 = float(r.dynamic_viscosity(10.0))
        mus.append(m10)
        etas.append(r.zero_shear_viscosity)
        devs.append(abs(m10 / 399 - 1) * 100)
        L.append(f"| {seed} | {m10:.1f} | {(m10 / 399 - 1) * 100:+.2f} | {r.zero_shear_viscosity:.0f} "
                 f"| {r.rmsd_pct:.2f} | {ra.arms} |")
    L.append("")
    L.append(f"μ′(10): mean {np.mean(mus):.1f}, range {min(mus):.1f}–{max(mus):.1f} Pa·s, largest "
             f"deviation {max(devs):.2f} % (test bound 3 %). Σμ: mean {np.mean(etas):.0f}, "
             f"range {min(etas):.0f}–{max(etas):.0f} Pa·s.")
    L.append("")

    # ---------------------------------------------------------------- timing
    w50, gp50, gpp50 = material1(50)
    a50, b50 = noisy(gp50, gpp50, 11)
    _, t4, t4max = timed(fit_maxwell, w50, a50, b50, arms=4)
    _, tb, tbmax = timed(fit_burgers, w50, a50, b50)
    _, ta, tamax = timed(fit_maxwell, w50, a50, b50, arms="auto", repeat=3)
    L.append("## 4. Timing")
    L.append("")
    L.append(f"On {platform.processor() or platform.machine()}, {os.cpu_count()} CPU(s), Python "
             f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}; "
             "50 points with 2 % noise, median (max) of repeats:")
    L.append("")
    L.append(f"- 4-arm Maxwell fit: {t4:.3f} s ({t4max:.3f} s); requirement < 5 s")
    L.append(f"- Burgers fit: {tb:.3f} s ({tbmax:.3f} s)")
    L.append(f"- Maxwell `--arms auto` (fits N = 1.. until N+1 no longer helps): {ta:.3f} s ({tamax:.3f} s)")
    L.append("")
    L.append("![material 1 fits](calibration.png)")
    L.append("")

    # ---------------------------------------------------------------- figure
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.loglog(w, gp, "o", mfc="none", color="C0", label="G′ material 1")
    ax.loglog(w, gpp, "s", mfc="none", color="C1", label="G″ material 1")
    wf = np.geomspace(W_LO, W_HI, 300)
    a, b = r4.moduli(wf)
    ax.loglog(wf, a, "-", color="C0", lw=1, label=f"4-arm Maxwell fit ({r4.rmsd_pct:.1g} %)")
    ax.loglog(wf, b, "-", color="C1", lw=1)
    a, b = full.moduli(wf)
    ax.loglog(wf, a, ":", color="0.4", label=f"one Burgers set ({full.rmsd_pct:.3g} %)")
    ax.loglog(wf, b, ":", color="0.4")
    for i, r in enumerate(subs):
        ws = np.geomspace(*r.omega_range, 50)
        a, b = r.moduli(ws)
        ax.loglog(ws, a, "k--", lw=1.5, label="Burgers per sub-range" if i == 0 else None)
        ax.loglog(ws, b, "k--", lw=1.5)
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel("G′, G″ [Pa]")
    ax.legend(fontsize=8)
    ax.set_title("Material 1: generalized Maxwell and Burgers fits", fontsize=10)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(args.png)), exist_ok=True)
    fig.savefig(args.png, dpi=90)
    plt.close(fig)

    text = "\n".join(L)
    if os.path.exists(args.out):   # the sections other scripts write (between their markers)
        kept = re.findall(r"<!-- (\w+): begin -->.*?<!-- \1: end -->",
                          open(args.out, encoding="utf-8").read(), re.S)
        old = open(args.out, encoding="utf-8").read()
        for name in kept:
            m = re.search(f"<!-- {name}: begin -->.*?<!-- {name}: end -->", old, re.S)
            text = text.rstrip("\n") + "\n\n" + m.group(0) + "\n"
    with open(args.out, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
