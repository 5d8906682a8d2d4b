"""Reading records: their status, the law parameters, the moduli table and the log–log plot,
and where the notebook finds a record (no Taichi)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

#: the record the README's main job writes (``tibpm scene run oscillatory_shear``)
MAIN_RECORD = Path("out") / "oscillatory_shear.nc"


def record_status(ds) -> str:
    """One line: whether the record is whole, and if not why it stopped and what it holds."""
    status = str(ds.attrs.get("status", "unknown (no status attribute)"))
    name = f"{ds.attrs.get('scene_name', '?')} (runner {ds.attrs.get('scene_runner', '?')})"
    if status == "complete":
        return f"record of scene {name}: complete"
    held = f"; it holds {ds.sizes['omega']} frequencies" if "omega" in ds.sizes else ""
    return f"PARTIAL record of scene {name}: the run stopped early ({status}){held}"


def law_parameters(ds) -> dict:
    """The ``law_parameters`` attribute as numbers ("inf", "-inf", "nan" back to floats)."""
    def number(v):
        if isinstance(v, list):
            return [number(x) for x in v]
        return float(v) if isinstance(v, str) else v

    return {k: number(v) for k, v in json.loads(ds.attrs["law_parameters"]).items()}


def find_record(start=None, name: Path = MAIN_RECORD, command: str | None = None) -> Path:
    """The record a notebook reads: ``$TIBPM_RECORD`` if set, else ``name`` (default
    ``out/oscillatory_shear.nc``) in ``start`` (default: the working directory, a notebook's own
    folder under jupyter) or in the nearest folder above it. Raises FileNotFoundError saying
    which ``command`` makes it (default the main job's) or how to name one."""
    command = command or "tibpm scene run oscillatory_shear"
    env = os.environ.get("TIBPM_RECORD")
    if env:
        if not Path(env).is_file():
            raise FileNotFoundError(f"TIBPM_RECORD = {env!r}: no such file (`{command}` in the "
                                    f"checkout writes {name})")
        return Path(env)
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / name).is_file():
            return folder / name
    raise FileNotFoundError(
        f"no record {name} in {here} or any folder above it: run `{command}` in the checkout "
        f"(it writes {name}), or set TIBPM_RECORD to a record's path")


def moduli_table(ds) -> str:
    """Plain-text table of a rheometer record: ω, G′ and G″ simulated (÷β) and analytic, error."""
    beta = float(ds["micro_macro_factor"])
    sym = "E" if ds.attrs.get("mode") == "compression" else "G"
    lines = [record_status(ds),
             f"micro-macro factor β = {beta:.6g}; {ds.attrs.get('particles')} particles, "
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
        from tibpm.analysis.viscoelastic import moduli

        gp, gpp = moduli(ds.attrs["law"], law_parameters(ds), wl)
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
