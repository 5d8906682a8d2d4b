"""Reading rheometer records: the moduli table and the log–log plot (no Taichi)."""

from __future__ import annotations

import numpy as np


def moduli_table(ds) -> str:
    """Plain-text table of a rheometer record: ω, G′ and G″ simulated (÷β) and analytic, error."""
    beta = float(ds["micro_macro_factor"])
    sym = "E" if ds.attrs.get("mode") == "compression" else "G"
    lines = [f"micro-macro factor β = {beta:.6g}; {ds.attrs.get('particles')} particles, "
             f"{ds.attrs.get('bonds')} bonds, law {ds.attrs.get('law')}, "
             f"wall time {ds.attrs.get('wall_time_s', float('nan')):.1f} s",
             f"{'ω [rad/s]':>11} {sym + '′sim/β [Pa]':>14} {sym + '′law [Pa]':>12} "
             f"{sym + '″sim/β [Pa]':>14} {sym + '″law [Pa]':>12} {'error [%]':>10} {'ω/ω₁':>7} "
             f"{'steps':>7}"]
    for n in range(ds.sizes["omega"]):
        lines.append(
            f"{float(ds.omega[n]):11.4g} {float(ds.storage_modulus[n]) / beta:14.6g} "
            f"{float(ds.storage_modulus_law[n]):12.6g} {float(ds.loss_modulus[n]) / beta:14.6g} "
            f"{float(ds.loss_modulus_law[n]):12.6g} {float(ds.relative_error[n]) * 100:10.4f} "
            f"{float(ds.omega_over_eigenfrequency[n]):7.4f} {int(ds.steps[n]):7d}")
    return "\n".join(lines)


def plot_moduli(ds, path):
    """Log–log PNG of G′ and G″ (simulated ÷ β, and the law's) against ω."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    beta = float(ds["micro_macro_factor"])
    sym = "E" if ds.attrs.get("mode") == "compression" else "G"
    w = ds.omega.values
    fig, ax = plt.subplots(figsize=(6, 4.2))
    wl = np.geomspace(w.min() / 2, w.max() * 2, 200)
    try:
        import json

        from .viscoelastic import moduli

        gp, gpp = moduli(ds.attrs["law"], json.loads(ds.attrs["law_parameters"]), wl)
        ax.loglog(wl, gp, "-", color="C0", label=f"{sym}′ law")
        ax.loglog(wl, gpp, "-", color="C1", label=f"{sym}″ law")
    except Exception:  # a record without law attributes: plot the stored values only
        ax.loglog(w, ds.storage_modulus_law, "-", color="C0", label=f"{sym}′ law")
        ax.loglog(w, ds.loss_modulus_law, "-", color="C1", label=f"{sym}″ law")
    ax.loglog(w, ds.storage_modulus / beta, "o", color="C0", label=f"{sym}′ simulated / β")
    ax.loglog(w, ds.loss_modulus / beta, "s", color="C1", label=f"{sym}″ simulated / β")
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel(f"{sym}′, {sym}″ [Pa]")
    ax.set_title(f"{ds.attrs.get('scene_name', '')}: law {ds.attrs.get('law', '')}, "
                 f"β = {beta:.4g}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
