"""Plot of a frequency-domain fit: G′, G″ data and model [Pa] against ω [rad/s] (log–log),
and the relative residuals model/data − 1 [%] below."""

from __future__ import annotations

import numpy as np

from tibpm.analysis.fit_common import FitResult, residuals


def plot_fit(path: str, full: FitResult, subs: list[tuple[str, FitResult]], title: str,
             bands: dict | None = None) -> None:
    """Write a PNG of the full-range fit ``full`` and the sub-range fits ``subs``
    ((label, result) pairs, dashed) to ``path``; ``bands`` (a
    :func:`tibpm.analysis.uncertainty.prediction_bands` dict) shades the confidence band of
    G′ and G″ at its ω, and its ``["bootstrap"]`` bands (when there) are drawn dotted."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1]})
    w = full.omega
    ax.loglog(w, full.storage, "o", mfc="none", color="C0", label="G' data")
    ax.loglog(w, full.loss, "s", mfc="none", color="C1", label="G'' data")
    wd = np.geomspace(w.min(), w.max(), 300)
    gp, gpp = full.moduli(wd)
    lab = "full range" if subs else f"{full.law} fit"
    ax.loglog(wd, gp, "-", color="C0", label=f"G' {lab}")
    ax.loglog(wd, gpp, "-", color="C1", label=f"G'' {lab}")
    if bands is not None:
        wb = np.asarray(bands["omega"], float)
        for key, colour in (("storage", "C0"), ("loss", "C1")):
            ax.fill_between(wb, bands[key]["low"], bands[key]["high"], color=colour, alpha=0.25,
                            lw=0, label=f"{100 * bands['level']:g} % band" if key == "storage"
                            else None)
        boot = bands.get("bootstrap")
        for key, colour in (("storage", "C0"), ("loss", "C1")) if boot else ():
            for side in ("low", "high"):
                ax.loglog(wb, boot[key][side], ":", color=colour, lw=1.0,
                          label=f"{100 * boot['level']:g} % bootstrap" if key == "storage"
                          and side == "low" else None)
    r = residuals(full.law, full.params, w, full.storage, full.loss) * 100
    ax2.semilogx(w, r[: w.size], "o-", color="C0", ms=3, label="G'")
    ax2.semilogx(w, r[w.size:], "s-", color="C1", ms=3, label="G''")
    for i, (label, s) in enumerate(subs):
        ws = np.geomspace(s.omega.min(), s.omega.max(), 60)
        a, b = s.moduli(ws)
        ax.loglog(ws, a, "--", color="k", lw=1.2, label="sub-range fits" if i == 0 else None)
        ax.loglog(ws, b, "--", color="k", lw=1.2)
        rs = residuals(s.law, s.params, s.omega, s.storage, s.loss) * 100
        ax2.semilogx(s.omega, rs[: s.omega.size], "k.", ms=3)
        ax2.semilogx(s.omega, rs[s.omega.size:], "k.", ms=3)
    ax.set_ylabel("modulus [Pa]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax2.axhline(0, color="0.5", lw=0.8)
    ax2.set_xlabel("omega [rad/s]")
    ax2.set_ylabel("model/data - 1 [%]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_spectrum(path: str, spectrum: dict, full: FitResult, title: str) -> None:
    """Write a PNG of a relaxation spectrum (``Spectrum.to_dict()``: H [Pa] against τ [s],
    log–log) with the discrete fit's arms k_i at τ_i (maxwell fits) and the data's window
    1/ω_max … 1/ω_min shaded."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    tau, h = np.asarray(spectrum["tau_s"]), np.asarray(spectrum["H_Pa"])
    ax.loglog(tau, np.where(h > 0, h, np.nan), "o-", ms=3, color="C2",  # H = 0: a gap
              label="H(tau), Tikhonov (GCV)")
    lo, hi = spectrum["omega_range"]
    ax.axvspan(1 / hi, 1 / lo, color="0.9", label="1/omega of the data")
    if full.arms is not None:
        k, mu = np.asarray(full.params["k"]), np.asarray(full.params["mu"])
        ax.loglog(mu / k, k, "kv", label=f"{full.arms} arms: k_i at tau_i")
    ax.set_xlabel("tau [s]")
    ax.set_ylabel("H [Pa]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
