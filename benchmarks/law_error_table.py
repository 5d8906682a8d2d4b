#!/usr/bin/env python3
"""Single-bond G′/G″ error of material 1 against Δt, for both bond-law updates (issue 3).

One bond of material 1 (generalized Maxwell, 4 arms) is driven with ε = ε₀ sin ωt through
:func:`tibpm.laws.bond_response`, i.e. the scenes' own Taichi channel update, at
ω = 0.6, 10 and 632 rad/s and 8 … 4096 steps per period. The run first covers at least 20 τ_max
(τ_max = 1.21 s; the start-up transient then is e^{−20} ≈ 2e-9 of the slow arm), then
``FIT_PERIODS`` whole periods, over which the stress is least-squares fitted to
a·sin ωt + b·cos ωt + c. G′ = a/ε₀ and G″ = b/ε₀ are compared with the closed form
(:func:`tibpm.analysis.viscoelastic.moduli`). The wall time is that of the bond_response
call (coefficients, transfer and the serial Taichi loop; the kernel is compiled beforehand;
the fastest of ``REPEATS`` calls),
so the table reads as error against run time at the level of one bond.

Usage::

    python benchmarks/law_error_table.py                   # writes results/law_error.md (+ .png)
    python benchmarks/law_error_table.py --out /tmp/x.md --no-plot
"""

from __future__ import annotations

import argparse
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

OMEGAS = (0.6, 10.0, 632.0)
STEPS_PER_PERIOD = tuple(2 ** k for k in range(3, 13))   # 8 … 4096
INTEGRATORS = ("exponential", "trapezoidal")
EPS0 = 1e-3
TRANSIENT_TAUS = 20.0
FIT_PERIODS = 4
REPEATS = 3


def measure(params, omega, steps_per_period, integrator):
    """(G′, G″, wall seconds, steps, Δt) of one run."""
    from tibpm.laws import bond_response
    from tibpm.analysis.viscoelastic import relaxation_times

    period = 2.0 * math.pi / omega
    dt = period / steps_per_period
    skip = math.ceil(TRANSIENT_TAUS * float(np.max(relaxation_times(params))) / period)
    n_periods = skip + FIT_PERIODS
    n = n_periods * steps_per_period + 1
    i = np.arange(n)
    phase = 2.0 * math.pi * (i % steps_per_period) / steps_per_period  # exact ωt mod 2π
    strain = EPS0 * np.sin(phase)
    wall = math.inf
    for _ in range(REPEATS):  # the fastest of a few: the machine is shared
        t0 = time.perf_counter()
        stress = bond_response("maxwell", params, strain, dt, integrator)
        wall = min(wall, time.perf_counter() - t0)
    sel = slice(skip * steps_per_period, n)
    ph = phase[sel]
    basis = np.column_stack([np.sin(ph), np.cos(ph), np.ones(ph.size)])
    a, b, _c = np.linalg.lstsq(basis, stress[sel], rcond=None)[0]
    return a / EPS0, b / EPS0, wall, n, dt


def run_table(params):
    from tibpm.analysis.viscoelastic import moduli, relaxation_times
    from tibpm.laws import bond_response

    bond_response("maxwell", params, np.zeros(8), 1e-3)   # compile once, outside the timings
    tau_min = float(np.min(relaxation_times(params)))
    rows = []
    for omega in OMEGAS:
        g1, g2 = (float(v) for v in moduli("maxwell", params, omega))
        for spp in STEPS_PER_PERIOD:
            row = {"omega": omega, "spp": spp, "G1": g1, "G2": g2}
            for integ in INTEGRATORS:
                m1, m2, wall, n, dt = measure(params, omega, spp, integ)
                row.update({"dt": dt, "dt_tau": dt / tau_min, "n": n,
                            f"{integ}_e1": m1 / g1 - 1.0, f"{integ}_e2": m2 / g2 - 1.0,
                            f"{integ}_wall": wall})
            rows.append(row)
            print(f"ω={omega:g} spp={spp}: exp {row['exponential_e1']:+.2e} "
                  f"{row['exponential_e2']:+.2e}  trap {row['trapezoidal_e1']:+.2e} "
                  f"{row['trapezoidal_e2']:+.2e}", file=sys.stderr)
    return rows


def order(sub, key):
    """log₂ of the error ratio over the last halving of Δt."""
    return float(np.log2(abs(sub[-2][key]) / abs(sub[-1][key])))


def lag_estimate(params, omega, dt):
    """G′ error that a half-step lag of the arms with τ < Δt would give: Σ μ_i ω² Δt/2 / G′."""
    from tibpm.analysis.viscoelastic import moduli

    k, mu = np.asarray(params["k"]), np.asarray(params["mu"])
    fast = mu / k < dt
    return float(np.sum(mu[fast]) * omega ** 2 * dt / 2 / moduli("maxwell", params, omega)[0])


def markdown(rows, params, command):
    import taichi as ti

    from tibpm.analysis.viscoelastic import relaxation_times

    taus = relaxation_times(params)
    lines = [
        "# Single-bond G′/G″ error of material 1 against the time step",
        "",
        "Issue 3. One bond of material 1 (generalized Maxwell: k = "
        f"{params['k']} Pa, μ = {params['mu']} Pa·s, k_e = {params['k_e']} Pa; "
        f"τ = {', '.join(f'{t:.3g}' for t in taus)} s) driven with ε = ε₀ sin ωt "
        f"(ε₀ = {EPS0:g}) through `tibpm.laws.bond_response` — the same Taichi channel update "
        "the scenes run (CPU, f64). After at least "
        f"{TRANSIENT_TAUS:g} τ_max of start-up the stress over {FIT_PERIODS} whole periods is "
        "fitted to a·sin ωt + b·cos ωt + c; the error is G′_fit/G′ − 1 and G″_fit/G″ − 1 "
        "against the closed form `tibpm.analysis.viscoelastic.moduli`. Wall time: the "
        "`bond_response` call alone (kernel compiled beforehand; fastest of "
        f"{REPEATS}), for the whole run of n steps (most of it the start-up at high ω). "
        "*order*: log₂ of the error ratio over the last halving of Δt.",
        "",
        "Regenerate:",
        "",
        "```",
        command,
        "```",
        "",
        f"Machine: {platform.machine()}, {platform.processor() or 'cpu'}; Python "
        f"{platform.python_version()}, Taichi {'.'.join(map(str, ti.__version__))}.",
        "",
    ]
    for omega in OMEGAS:
        sub = [r for r in rows if r["omega"] == omega]
        g1, g2 = sub[0]["G1"], sub[0]["G2"]
        lines += [
            f"## ω = {omega:g} rad/s (G′ = {g1:.6g} Pa, G″ = {g2:.6g} Pa)",
            "",
            "| steps/period | Δt (s) | Δt/τ_min | n steps | exponential G′ err | "
            "exponential G″ err | exp. wall (ms) | trapezoidal G′ err | trapezoidal G″ err | "
            "trap. wall (ms) |",
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for r in sub:
            lines.append(
                f"| {r['spp']} | {r['dt']:.3e} | {r['dt_tau']:.3g} | {r['n']} | "
                f"{r['exponential_e1']:+.2e} | {r['exponential_e2']:+.2e} | "
                f"{1e3 * r['exponential_wall']:.2f} | {r['trapezoidal_e1']:+.2e} | "
                f"{r['trapezoidal_e2']:+.2e} | {1e3 * r['trapezoidal_wall']:.2f} |")
        orders = {key: order(sub, key) for key in
                  ("exponential_e1", "exponential_e2", "trapezoidal_e1", "trapezoidal_e2")}
        lines.append(f"| *order* | | | | {orders['exponential_e1']:.2f} | "
                     f"{orders['exponential_e2']:.2f} | | {orders['trapezoidal_e1']:.2f} | "
                     f"{orders['trapezoidal_e2']:.2f} | |")
        lines.append("")
    walls = np.array([r[f"{i}_wall"] for r in rows for i in INTEGRATORS])
    steps = np.array([r["n"] for r in rows for _ in INTEGRATORS])
    big = steps > 100_000
    lines += [
        "## Reading",
        "",
        f"- Cost: {1e9 * np.median(walls[big] / steps[big]):.1f} ns per step on one bond "
        "(median over runs above 10⁵ steps; short runs are dominated by the launch). Both "
        "updates run the same compiled kernel, only the coefficients differ, so their cost per "
        "step is the same (differences in the table are noise of a shared machine) and the "
        "error at equal cost is the error at equal Δt.",
        "- The trapezoidal update converges as Δt² at every ω, whatever Δt/τ_min: in steady "
        "state it is the bilinear transform of the law, G*(ω̃) at the warped frequency "
        "ω̃ = (2/Δt) tan(ωΔt/2), even while its arm with τ = 1.6e-5 s rings in transients "
        "(see tests/laws/test_laws.py for the ringing).",
        "- The exponential (L-stable) update converges as Δt² once Δt < τ_min (ω = 632, the "
        "last rows: Δt/τ_min < 1), but its G′ converges only as Δt while Δt ≫ τ_min "
        "(ω = 0.6 and 10). It is exact for the piecewise-linear strain between samples, and an "
        "arm with τ ≪ Δt then carries μ × the secant rate of the last step, i.e. the smooth "
        "strain rate half a step late; that lag adds ≈ Σ_{τ_i<Δt} μ_i ω² (Δt/2) / G′ to "
        "G′ — "
        + ", ".join(
            f"ω = {omega:g}: {lag_estimate(params, omega, sub[-1]['dt']):.2e} predicted, "
            f"{sub[-1]['exponential_e1']:.2e} measured at {sub[-1]['spp']} steps/period"
            for omega in OMEGAS[:2]
            for sub in [[r for r in rows if r["omega"] == omega]])
        + ". G″ stays second order. At equal Δt the trapezoidal moduli are the more accurate "
        "ones here; the exponential update is the one that does not ring, and its stable Δt is "
        "never smaller (its flip moduli k_i tanh(z/2)/(z/2) ≤ k_i; tests/laws/test_laws_stability.py)."
        ,
        "",
    ]
    return "\n".join(lines)


def plot(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    for omega, color in zip(OMEGAS, ("C0", "C1", "C2")):
        sub = [r for r in rows if r["omega"] == omega]
        spp = [r["spp"] for r in sub]
        for integ, style in zip(INTEGRATORS, ("-o", "--s")):
            label = f"ω = {omega:g}, {integ}"
            for ax, key in ((axes[0], "e1"), (axes[1], "e2")):
                ax.loglog(spp, [max(abs(r[f"{integ}_{key}"]), 1e-16) for r in sub], style,
                          color=color, ms=3, label=label)
            axes[2].loglog([1e3 * r[f"{integ}_wall"] for r in sub],
                           [max(abs(r[f"{integ}_e1"]), abs(r[f"{integ}_e2"])) for r in sub],
                           style, color=color, ms=3, label=label)
    for ax, title in ((axes[0], "|G′ error|"), (axes[1], "|G″ error|")):
        ax.set_xlabel("steps per period")
        ax.set_title(f"{title}, material 1, one bond")
        ax.set_xscale("log", base=2)
    axes[2].set_xlabel("wall time of the whole run (ms), incl. 20 τ_max start-up")
    axes[2].set_title("max(|G′ err|, |G″ err|) against run time")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1]
                                          / "results" / "law_error.md"))
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)

    from tibpm.analysis.viscoelastic import MATERIAL_1
    from tibpm.runtime import init_taichi

    init_taichi("cpu", "f64")
    rows = run_table(MATERIAL_1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/law_error_table.py" + (
        "" if out == Path(ap.get_default("out")) else f" --out {args.out}")
    text = markdown(rows, MATERIAL_1, command)
    if not args.no_plot:
        png = out.with_suffix(".png")
        plot(rows, png)
        text += f"\n![error against wall time]({png.name})\n"
    out.write_text(text)
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
