"""tibpm's master curve against the tools rheologists use, on the same data: material 1's
sweeps at four temperatures shifted by a known WLF (C₁ = 8.86, C₂ = 101.6 K, T_ref = 150 °C),
16 points each (0.6–632 rad/s), 2 % noise (the set of tests/analysis/test_calibrate_master.py).
Tools that do not import are reported as skipped with the reason. Writes its section of
results/calibration.md (between the comparison markers):

    python benchmarks/calibration_compare.py        # run it where the other tools install

mastercurves (PyPI) superposes one quantity at a time by Gaussian-process regression of
log y against log x; it is run on log G′ and on log G″ with a multiplicative horizontal
shift (its Multiply transform), the reference then moved to 150 °C (change_ref).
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
from tibpm.analysis.frequency_fit import fit_data  # noqa: E402
from tibpm.analysis.shift import shift_to_master, wlf_log10_shift  # noqa: E402

from calibration_coverage import write_section  # noqa: E402

M1 = ve.MATERIAL_1
T_REF = 423.15
TEMPS = T_REF + np.array([-10.0, 0.0, 10.0, 20.0])
OMEGA = np.geomspace(0.6, 632.4, 16)
BEGIN, END = "<!-- comparison: begin -->", "<!-- comparison: end -->"


def sweeps(noise=0.02, seed=3):
    """[(T K, ω, G′, G″)] of the test's WLF set."""
    rng = np.random.default_rng(seed)
    true = wlf_log10_shift(TEMPS, T_REF, 8.86, 101.6)
    out = []
    for temp, la in zip(TEMPS, true):
        gp, gpp = ve.moduli("maxwell", M1, OMEGA * 10 ** la)
        out.append((temp, OMEGA, gp * (1 + noise * rng.standard_normal(OMEGA.size)),
                    gpp * (1 + noise * rng.standard_normal(OMEGA.size))))
    return out, true


def ours(data):
    rows = {}
    for model in ("free", "wlf"):
        t0 = time.perf_counter()
        res = shift_to_master(data, T_REF, model=model)
        fit = fit_data("maxwell", res.omega, res.storage, res.loss, arms=4, n_starts=0)
        rows[f"tibpm {model}"] = {"log10_a": res.log10_a, "s": time.perf_counter() - t0,
                                  "rmsd": fit.rmsd_pct,
                                  "mu10": float(fit.dynamic_viscosity(10.0)),
                                  "eta0": fit.zero_shear_viscosity}
    return rows


def mastercurves_rows(data):
    """{label: {"log10_a", "s"}} from mastercurves, or the reason it is skipped."""
    try:
        from mastercurves import MasterCurve
        from mastercurves.transforms import Multiply
    except ImportError as exc:
        return f"mastercurves does not import here ({exc})"
    rows = {}
    for label, col in (("G′", 2), ("G″", 3)):
        t0 = time.perf_counter()
        mc = MasterCurve()
        mc.add_data([np.log(d[1]) for d in data], [np.log(d[col]) for d in data],
                    [float(d[0]) for d in data])
        mc.add_htransform(Multiply())
        mc.superpose()
        mc.change_ref(T_REF)
        a = np.asarray(mc.hparams[0], float)
        # mastercurves' a shifts x by x·a onto the reference: tibpm's a_T (master ω = a_T ω)
        rows[f"mastercurves {label}"] = {"log10_a": np.log10(a), "s": time.perf_counter() - t0}
    return rows


def reptate_reason() -> str:
    """Why RepTate gives no row: its automatic TTS shift (TheoryTTSShiftAutomatic) and its
    pyReSpect-derived spectrum (TheoryShanbhagMaxwellModes) are Qt theory classes of its
    application (constructed with a parent dataset and axes); where even their modules do not
    import, that error is the reason."""
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    try:
        from PySide6.QtWidgets import QApplication

        _app = QApplication.instance() or QApplication([])  # noqa: F841 - modules need it
        import RepTate
    except Exception as exc:   # noqa: BLE001 - any failure to import is a skip
        return f"RepTate does not import here ({type(exc).__name__}: {exc})"
    import importlib

    errors = []
    for name in ("TheoryTTS_Automatic", "TheoryShanbhagMaxwellModes"):
        try:
            importlib.import_module(f"RepTate.theories.{name}")
        except Exception as exc:   # noqa: BLE001
            text = re.sub(r"\s*\(/[^)]*\)", "", str(exc))   # no machine paths
            errors.append(f"{name}: {type(exc).__name__}: {text}")
    if errors:
        import scipy

        return (f"RepTate {getattr(RepTate, '__version__', '')} installs from the package "
                f"index (with PySide6), but its automatic shift and its spectrum theories do "
                f"not import with scipy {scipy.__version__} (" + "; ".join(errors) + ")")
    return ("RepTate's shift and spectrum theories import, but are Qt theory classes of its "
            "application (a parent dataset and axes), with no call a script can make")


def section(data, true, rows, skipped, command) -> str:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=HERE,
                            capture_output=True, text=True).stdout.strip() or "?"
    lines = [BEGIN, "## 6. Comparison with mastercurves, pyReSpect and RepTate", "",
             f"Regenerate with `{command}` in an environment where the tools install (measured "
             f"at {commit}). Data: material 1 at 140, 150, 160, 170 °C shifted by WLF "
             "(C₁ = 8.86, C₂ = 101.6 K, T_ref = 150 °C), 16 points each over 0.6–632 rad/s, "
             "2 % noise on G′ and G″ (seed 3, the set of tests/analysis/test_calibrate_master.py). "
             "a_T: master ω = a_T ω; error = a_T/a_T,true − 1.", "",
             "| method | " + " | ".join(f"a_T {t - 273.15:g} °C (err %)" for t in TEMPS)
             + " | max err % | RMSD 4-arm % | time s |",
             "|---|" + "---:|" * (len(TEMPS) + 3)]
    lines.append("| true (WLF) | " + " | ".join(f"{10 ** v:.4g}" for v in true)
                 + " | – | – | – |")
    for label, r in rows.items():
        err = 10 ** (np.asarray(r["log10_a"]) - true) - 1
        lines.append(f"| {label} | " + " | ".join(
            f"{10 ** v:.4g} ({100 * e:+.2f})" for v, e in zip(r["log10_a"], err))
            + f" | {100 * np.max(np.abs(err)):.2f} | "
            + (f"{r['rmsd']:.2f}" if "rmsd" in r else "–") + f" | {r['s']:.2f} |")
    lines += ["", "tibpm's master curve refitted by 4 arms: " + "; ".join(
        f"{k}: μ′(10) {r['mu10']:.1f} Pa·s, η₀ {r['eta0']:.0f} Pa·s" for k, r in rows.items()
        if "mu10" in r) + " (material 1: 398.9 and 4256 Pa·s). mastercurves ran with its "
        "defaults (Gaussian processes with a fixed noise of 0.04 in log y, a uniform prior on "
        "the shift between neighbouring temperatures); it superposes one quantity at a time, "
        "so G′ and G″ give two sets of shifts, and it fits no law (no RMSD). tibpm fits both "
        "moduli at once against a Maxwell-grid master curve (variable projection).", ""]
    lines += [f"Skipped: {s}." for s in skipped]
    lines.append(END)
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(HERE, "..", "results", "calibration.md"))
    args = ap.parse_args(argv)
    data, true = sweeps()
    rows = ours(data)
    skipped = ["pyReSpect: not on the package index (PyPI has no pyReSpect or pyrespect; it "
               "is a repository of scripts), so no spectrum comparison"]
    mc = mastercurves_rows(data)
    if isinstance(mc, str):
        skipped.append(mc)
    else:
        rows.update(mc)
    skipped.append(reptate_reason())
    text = section(data, true, rows, skipped, "python benchmarks/calibration_compare.py")
    write_section(args.out, text, BEGIN, END)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
