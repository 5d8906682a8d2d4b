"""Coverage of the fit's 95 % intervals: material 1 sampled as the source's data (16 points,
0.6–632 rad/s, 5 a decade) with 2 % relative Gaussian noise on G′ and G″, fitted by 4 arms;
the share of the sets whose interval of μ′(10 rad/s) and of η₀ holds the true value, for the
linearised covariance and the two bootstraps (residuals, pairs) of tibpm.analysis.uncertainty.
Writes its section of results/calibration.md (between the coverage markers; no Taichi):

    python benchmarks/calibration_coverage.py [--sets 200] [--boot 100] [--boot-sets 200]
        [--pairs-sets 200]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from tibpm.analysis import viscoelastic as ve  # noqa: E402
from tibpm.analysis.fit_arms import fit_maxwell  # noqa: E402
from tibpm.analysis.uncertainty import frequency_bootstrap, parameter_covariance  # noqa: E402

M1 = ve.MATERIAL_1
OMEGA = np.geomspace(0.6, 632.4, 16)
MU10 = float(ve.dynamic_viscosity("maxwell", M1, 10.0))
ETA0 = ve.zero_shear_viscosity("maxwell", M1)
BEGIN, END = "<!-- coverage: begin -->", "<!-- coverage: end -->"


def noisy_set(rng, noise=0.02):
    """G′, G″ (16,) of material 1 at OMEGA with relative Gaussian noise."""
    gp, gpp = ve.moduli("maxwell", M1, OMEGA)
    return (gp * (1 + noise * rng.standard_normal(OMEGA.size)),
            gpp * (1 + noise * rng.standard_normal(OMEGA.size)))


def quantities(p):
    return (float(ve.dynamic_viscosity("maxwell", p, 10.0)),
            ve.zero_shear_viscosity("maxwell", p))


def coverage(n_sets: int, n_boot: int, boot_sets: int, pairs_sets: int, seed: int = 2024):
    """{method: (sets, hits (2,), mean relative width (2,))}, elapsed s."""
    rng = np.random.default_rng(seed)
    out = {name: [0, np.zeros(2), np.zeros(2)] for name in ("covariance", "residuals", "pairs")}
    truth = np.array([MU10, ETA0])
    t0 = time.perf_counter()
    for i in range(n_sets):
        gp, gpp = noisy_set(rng)
        fit = fit_maxwell(OMEGA, gp, gpp, arms=4, n_starts=0)
        ests = [("covariance", parameter_covariance("maxwell", fit.params, OMEGA, gp, gpp))]
        for kind, limit in (("residuals", boot_sets), ("pairs", pairs_sets)):
            if i < limit and n_boot:
                ests.append((kind, frequency_bootstrap("maxwell", fit.params, OMEGA, gp, gpp,
                                                       n_boot, seed=i, kind=kind)))
        if (i + 1) % 20 == 0:
            print(f"{i + 1}/{n_sets} sets, {time.perf_counter() - t0:.0f} s", file=sys.stderr,
                  flush=True)
        for name, est in ests:
            lo = np.empty(2)
            hi = np.empty(2)
            for j, f in enumerate((lambda p: quantities(p)[0], lambda p: quantities(p)[1])):
                v, lo[j], hi[j] = (float(a) for a in est.interval(f))
            row = out[name]
            row[0] += 1
            row[1] += (lo <= truth) & (truth <= hi)
            row[2] += (hi - lo) / truth
    return out, time.perf_counter() - t0


def section(out, n_boot, elapsed, command) -> str:
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                                capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = "?"
    lines = [BEGIN, "## 5. Coverage of the 95 % intervals", "",
             f"Regenerate with `{command}` (measured at {commit}, "
             f"{elapsed:.0f} s on a shared 2-core machine, load about 20). Material 1 sampled as the source's "
             "data (16 points, 0.6–632 rad/s, 5 a decade), 2 % relative Gaussian noise on G′ "
             "and G″, 4-arm fit; a set is covered when its 95 % interval holds the true value "
             f"(μ′(10) = {MU10:.2f} Pa·s, η₀ = {ETA0:.1f} Pa·s). Width: the mean of "
             "(high − low)/true.", "",
             "| intervals | sets | μ′(10) covered | η₀ covered | width μ′(10) | width η₀ |",
             "|---|---:|---:|---:|---:|---:|"]
    label = {"covariance": "linearised covariance (Student t)",
             "residuals": f"bootstrap, residuals resampled ({n_boot} refits)",
             "pairs": f"bootstrap, data points resampled ({n_boot} refits)"}
    for name, (n, hits, width) in out.items():
        if n:
            lines.append(f"| {label[name]} | {n} | {100 * hits[0] / n:.1f} % | "
                         f"{100 * hits[1] / n:.1f} % | {100 * width[0] / n:.2f} % | "
                         f"{100 * width[1] / n:.2f} % |")
    lines += ["", "With 200 sets a true 95 % shows as 92–98 % (binomial 95 % range); the "
              "requirement is 90–98 %. Both bootstraps refit each resample from the fit by the "
              "variable projection (log τ_i; k_i, k_e by NNLS). Residuals: the fit's 32 "
              "relative residuals, centred and × sqrt(32/23), drawn onto the fitted curve at "
              "the data's ω (`--bootstrap-kind residuals`, the default). Pairs: the 16 "
              "(ω, G′, G″) rows drawn with replacement, percentiles × sqrt(32/23) "
              "(`--bootstrap-kind pairs`); a draw misses the lowest ω in (15/16)¹⁶ = 36 % of "
              "the resamples, its η₀ is then an extrapolation of the slowest arm (τ = 1.21 s "
              "against 1/ω_min = 1.67 s), hence its wide η₀ intervals. "
              "`tests/analysis/test_calibrate_uncertainty.py` and "
              "`tests/analysis/test_calibrate_intervals.py` check the rates on fewer sets.", END]
    return "\n".join(lines)


def write_section(path: str, text: str, begin: str = BEGIN, end: str = END) -> None:
    """Put ``text`` between the markers ``begin`` … ``end`` of ``path`` (appended when
    absent)."""
    old = open(path, encoding="utf-8").read() if os.path.exists(path) else ""
    pat = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    new = pat.sub(lambda _: text, old) if pat.search(old) else old.rstrip("\n") + "\n\n" + text
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(new.rstrip("\n") + "\n")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--boot", type=int, default=100, help="bootstrap refits per set")
    ap.add_argument("--boot-sets", type=int, default=200,
                    help="sets that also get residual-bootstrap intervals (the first ones)")
    ap.add_argument("--pairs-sets", type=int, default=200,
                    help="sets that also get pairs-bootstrap intervals (the first ones)")
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results", "calibration.md"))
    args = ap.parse_args(argv)
    out, elapsed = coverage(args.sets, args.boot, args.boot_sets, args.pairs_sets)
    text = section(out, args.boot, elapsed,
                   f"python benchmarks/calibration_coverage.py --sets {args.sets} --boot "
                   f"{args.boot} --boot-sets {args.boot_sets} --pairs-sets {args.pairs_sets}")
    write_section(args.out, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
