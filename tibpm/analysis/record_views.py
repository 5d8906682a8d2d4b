"""What ``tibpm analyze`` (and the end of ``tibpm scene run``) says of a record of any runner:
a plain-text summary (the status first, then the measured values beside the exact ones) and a
PNG. A joined sweep record gets one summary per combination of its swept keys that are not a
dimension of the scene's own record (no Taichi)."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np


#: (dimension, what it counts) by which a partial record says what it holds
HELD = (("omega", "frequencies"), ("particles", "resolutions"), ("time", "samples"))


def record_status(ds) -> str:
    """One line: whether the record is whole, and if not why it stopped and what it holds."""
    status = str(ds.attrs.get("status", "unknown (no status attribute)"))
    name = f"{ds.attrs.get('scene_name', '?')} (runner {ds.attrs.get('scene_runner', '?')})"
    if status == "complete":
        return f"record of scene {name}: complete"
    held = next((f"; it holds {ds.sizes[dim]} {what}" for dim, what in HELD if dim in ds.sizes),
                "")
    return f"PARTIAL record of scene {name}: the run stopped early ({status}){held}"


def law_parameters(ds) -> dict:
    """The ``law_parameters`` attribute as numbers ("inf", "-inf", "nan" back to floats)."""
    def number(v):
        if isinstance(v, list):
            return [number(x) for x in v]
        return float(v) if isinstance(v, str) else v

    return {k: number(v) for k, v in json.loads(ds.attrs["law_parameters"]).items()}


# ----------------------------------------------------------------------------- sweeps
def sweep_points(ds) -> list[tuple[str, object]]:
    """``[(label, record of one combination)]`` over the dimensions a sweep added to ``ds``
    (``[("", ds)]`` for a scene's record); the label names the swept keys and their values."""
    dims = json.loads(ds.attrs.get("sweep_dimensions", "{}") or "{}")
    added = [d for d, key in dims.items() if d == key.replace(".", "_") and d in ds.dims]
    if not added:
        return [("", ds)]
    points = []
    for idx in itertools.product(*[range(ds.sizes[d]) for d in added]):
        where = dict(zip(added, idx))
        label = ", ".join(f"{dims[d]} = {_value(ds[d].values[i])}" for d, i in where.items())
        points.append((label, ds.isel(where)))
    return points


def _value(v) -> str:
    return f"{float(v):g}" if np.issubdtype(np.asarray(v).dtype, np.number) else str(v)


# ----------------------------------------------------------------------------- summaries
def summary(ds) -> str:
    """The record's status line, then its runner's summary (per sweep combination)."""
    table = TABLES.get(ds.attrs.get("scene_runner"), scalar_table)
    lines = [record_status(ds)]
    for label, point in sweep_points(ds):
        if label:
            lines.append(f"-- {label}")
        lines.append(table(point))
    from tibpm.analysis.ensembles import ensemble_lines

    lines.extend(ensemble_lines(ds))
    return "\n".join(lines)


def _number(ds, name: str) -> float:
    return float(ds[name]) if name in ds else float("nan")


def _error(measured: float, exact: float) -> str:
    if not (math.isfinite(measured) and math.isfinite(exact)) or exact == 0:
        return f"{'-':>10}"
    return f"{abs(measured - exact) / abs(exact) * 100:10.4f}"


def comparison(rows, measured="measured", exact="exact") -> str:
    """Lines of ``(what, unit, measured, exact)`` rows with their relative error [%]."""
    lines = [f"{'':34} {measured:>13} {exact:>13} {'error [%]':>10}"]
    for what, unit, m, e in rows:
        lines.append(f"{what + f' [{unit}]':34} {m:13.6g} {e:13.6g} {_error(m, e)}")
    return "\n".join(lines)


def _run_line(ds) -> str:
    return (f"{ds.attrs.get('particles', '?')} particles, {ds.attrs.get('bonds', '?')} bonds, "
            f"law {ds.attrs.get('law', '?')}, wall time "
            f"{float(ds.attrs.get('wall_time_s', float('nan'))):.1f} s")


def rheometer_table(ds) -> str:
    """ω, G′ and G″ simulated (÷β) and of the law, error, ω/ω₁ and steps of one rheometer."""
    beta = float(ds["micro_macro_factor"])
    sym = "E" if ds.attrs.get("mode") == "compression" else "G"
    lines = [f"micro-macro factor β = {beta:.6g}; {_run_line(ds)}",
             f"{'ω [rad/s]':>11} {sym + '′sim/β [Pa]':>14} {sym + '′law [Pa]':>12} "
             f"{sym + '″sim/β [Pa]':>14} {sym + '″law [Pa]':>12} {'error [%]':>10} {'ω/ω₁':>7} "
             f"{'steps':>7}"]
    for n in range(ds.sizes.get("omega", 0)):
        lines.append(
            f"{float(ds.omega[n]):11.4g} {float(ds.storage_modulus[n]) / beta:14.6g} "
            f"{float(ds.storage_modulus_law[n]):12.6g} {float(ds.loss_modulus[n]) / beta:14.6g} "
            f"{float(ds.loss_modulus_law[n]):12.6g} {float(ds.relative_error[n]) * 100:10.4f} "
            f"{float(ds.omega_over_eigenfrequency[n]):7.4f} {int(ds.steps[n]):7d}")
    return "\n".join(lines)


CELL_FACTORS = ("shear_factor", "bulk_factor", "uniaxial_strain_factor", "poisson_ratio")


def periodic_cell_table(ds) -> str:
    """The cell's factors beside the oracle's; in the oscillatory mode G′, G″ of the cell
    beside C66 (oracle) × the law's."""
    lines = [f"periodic cell, mode {ds.attrs.get('mode', '?')}; {_run_line(ds)}",
             comparison([(name.replace("_", " "), "1", _number(ds, name),
                          _number(ds, f"{name}_oracle")) for name in CELL_FACTORS
                         if name in ds or f"{name}_oracle" in ds], "cell", "oracle")]
    if "storage_modulus" in ds:
        lines.append(f"{'ω [rad/s]':>11} {'G′cell [Pa]':>13} {'G′pred [Pa]':>13} "
                     f"{'G″cell [Pa]':>13} {'G″pred [Pa]':>13} {'error [%]':>10} {'steps':>7}")
        for n in range(ds.sizes["omega"]):
            lines.append(
                f"{float(ds.omega[n]):11.4g} {float(ds.storage_modulus[n]):13.6g} "
                f"{float(ds.storage_modulus_predicted[n]):13.6g} "
                f"{float(ds.loss_modulus[n]):13.6g} {float(ds.loss_modulus_predicted[n]):13.6g} "
                f"{float(ds.relative_error[n]) * 100:10.4f} {int(ds.steps[n]):7d}")
    return "\n".join(lines)


def _peak(ds, name: str, exact: str):
    """(measured, exact) of ``name`` at the sample of its largest magnitude."""
    if name not in ds or exact not in ds or ds[name].size == 0:
        return float("nan"), float("nan")
    k = int(np.nanargmax(np.abs(ds[name].values)))
    return float(ds[name].values[k]), float(ds[exact].values[k])


def _last(ds, name: str) -> float:
    return float(ds[name].values[-1]) if name in ds and ds[name].size else float("nan")


def extrusion_table(ds) -> str:
    """The measured viscosities and the peak plate stress beside the exact prediction."""
    rows = [("compression viscosity", "Pa s", _number(ds, "compression_viscosity"),
             _number(ds, "compression_viscosity_exact")),
            ("relaxation viscosity", "Pa s", _number(ds, "relaxation_viscosity"),
             _number(ds, "relaxation_viscosity_exact")),
            ("peak plate stress", "Pa", *_peak(ds, "stress", "stress_predicted")),
            ("… for the sample's strain", "Pa", *_peak(ds, "stress", "stress_predicted_sample"))]
    return "\n".join([f"extrusion ({ds.attrs.get('outlet', '?')}); {_run_line(ds)}",
                      comparison(rows),
                      f"the source's estimates: μ′ = "
                      f"{_number(ds, 'heuristic_compression_viscosity'):.6g} Pa s, η₀ = "
                      f"{_number(ds, 'heuristic_relaxation_viscosity'):.6g} Pa s; broken bonds "
                      f"{_last(ds, 'broken_bonds'):g}, extruded particles "
                      f"{_last(ds, 'extruded_particles'):g}"])


def gravity_flow_table(ds) -> str:
    """The flow rate, the axial viscosity and the settlement beside the exact prediction."""
    rows = [("flow rate", "1/s", _number(ds, "flow_rate"), _number(ds, "flow_rate_exact")),
            ("axial viscosity", "Pa s", _number(ds, "viscosity_axial"),
             _number(ds, "viscosity_axial_exact")),
            ("final settlement", "m", _last(ds, "settlement"),
             _last(ds, "settlement_predicted"))]
    return "\n".join([f"gravity flow; {_run_line(ds)}", comparison(rows),
                      f"walls' viscosity τ/ε̇ = {_number(ds, 'viscosity_walls'):.6g} Pa s; the "
                      f"source's estimate μ′ = {_number(ds, 'heuristic_viscosity'):.6g} Pa s, "
                      f"η₀ = {_number(ds, 'zero_shear_viscosity'):.6g} Pa s; outflow "
                      f"{_last(ds, 'outflow_mass'):.6g} kg"])


def free_vibration_table(ds) -> str:
    """The samples, the strain's start and end, the largest kinetic energy and, where the
    scene has them, the terms' recorded values."""
    t = ds["time"].values
    lines = [f"free vibration; {_run_line(ds)}",
             f"{t.size} samples over {t[-1] if t.size else 0:.6g} s; mean bond strain "
             f"{_first(ds, 'mean_bond_strain'):.6g} → {_last(ds, 'mean_bond_strain'):.6g}; "
             f"largest kinetic energy {np.nanmax(ds['kinetic_energy'].values, initial=0):.6g} J"]
    for name in ("wall_force", "wall_torque", "broken_bonds", "neighbour_rebuilds"):
        if name in ds:
            last = ds[name].values[-1] if "time" in ds[name].dims else ds[name].values
            lines.append(f"{name} at the end [{ds[name].attrs.get('units', '')}]: "
                         f"{np.array2string(np.asarray(last), precision=4)}")
    return "\n".join(lines)


def _first(ds, name: str) -> float:
    return float(ds[name].values[0]) if name in ds and ds[name].size else float("nan")


def _or_no_closed_form(value: float, fmt: str) -> str:
    """``value`` formatted, or "no closed form" (padded alike) where it is NaN."""
    width = int(fmt.split(".")[0])
    return format(value, fmt) if math.isfinite(value) else f"{'no closed form':>{width}}"


def _with_interval(ds, name: str, n=None) -> str:
    """``value`` (11 wide) or ``value ± half-width`` where ``NAME_ci95`` is finite."""
    from tibpm.analysis.ensembles import interval_text

    pick = (lambda v: v) if n is None else (lambda v: v[n])
    half = float(pick(ds[f"{name}_ci95"])) if f"{name}_ci95" in ds else float("nan")
    return f"{interval_text(float(pick(ds[name])), half):>11}"


def size_convergence_table(ds) -> str:
    """Plain-text table of a size_convergence record (σ/ε ± the 95 % interval over seeds)."""
    lines = [f"packing {ds.attrs.get('packing', '?')}, {ds.attrs.get('seeds', 1)} seed(s), "
             f"{ds.attrs.get('method', 'dynamic')}, law modulus "
             f"{float(ds['law_modulus']):.6g} Pa, ω = {ds.attrs.get('omega_rad_s', '?')} rad/s",
             f"{'N':>6} {'d [mm]':>7} {'bonds':>6} {'σ/ε [Pa]':>11} {'analytic':>10} "
             f"{'error [%]':>10} {'residual':>8} {'steps':>6} {'wall [s]':>8}"]
    for n in range(ds.sizes["particles"]):
        lines.append(
            f"{int(ds['particles'][n]):6d} {float(ds['diameter'][n]) * 1e3:7.3f} "
            f"{float(ds['bonds'][n]):6.0f} {_with_interval(ds, 'modulus', n)} "
            f"{_or_no_closed_form(float(ds['modulus_analytic'][n]), '10.6g')} "
            f"{_or_no_closed_form(float(ds['relative_error'][n]) * 100, '10.4f')} "
            f"{float(ds['fit_residual'][n]):8.4f} "
            f"{int(ds['steps'][n]):6d} {float(ds['wall_time'][n]):8.2f}")
    ch = ", ".join(f"{float(c):+.5g}" for c in ds["modulus_change"].values)
    lines.append(f"change per refinement [Pa]: {ch or '-'}")
    lines.append(f"Richardson limit: {_with_interval(ds, 'modulus_limit')} Pa (observed order "
                 f"{float(ds['richardson_order']):.3g}); first order: "
                 f"{float(ds['modulus_limit_first_order']):.6g} Pa")
    return "\n".join(lines)


def scalar_table(ds) -> str:
    """A record of a runner without a summary of its own: its scalar variables."""
    lines = [f"runner {ds.attrs.get('scene_runner', '?')}: its scalar variables"]
    for name, var in ds.data_vars.items():
        if var.ndim == 0 and np.issubdtype(var.dtype, np.number):
            lines.append(f"  {name} = {float(var):.6g} {var.attrs.get('units', '')}")
    return "\n".join(lines)


TABLES = {"oscillatory_shear": rheometer_table, "periodic_cell": periodic_cell_table,
          "extrusion": extrusion_table, "gravity_flow": gravity_flow_table,
          "free_vibration": free_vibration_table, "size_convergence": size_convergence_table}


# ----------------------------------------------------------------------------- plots
def _moduli_axes(ax, ds, label, k, sym="G"):
    """G′, G″ of one rheometer (÷β) as points, the law's as lines, colours by ``k``."""
    beta = float(ds["micro_macro_factor"])
    w = ds.omega.values
    wl = np.geomspace(w.min() / 2, w.max() * 2, 200)
    try:
        from tibpm.analysis.viscoelastic import moduli

        gp, gpp = moduli(ds.attrs["law"], law_parameters(ds), wl)
    except Exception:  # a record without law attributes: the stored values only
        wl, gp, gpp = w, ds.storage_modulus_law.values, ds.loss_modulus_law.values
    if k == 0:
        ax.loglog(wl, gp, "-", color="C0", label=f"{sym}′ law")
        ax.loglog(wl, gpp, "-", color="C1", label=f"{sym}″ law")
    tail = f" ({label})" if label else ""
    ax.loglog(w, ds.storage_modulus / beta, "o", color=f"C{2 * k}",
              label=f"{sym}′ simulated / β{tail}")
    ax.loglog(w, ds.loss_modulus / beta, "s", color=f"C{2 * k + 1}",
              label=f"{sym}″ simulated / β{tail}")
    ax.set_xlabel("ω [rad/s]")
    ax.set_ylabel(f"{sym}′, {sym}″ [Pa]")


def rheometer_plot(ax, ds, label, k):
    _moduli_axes(ax, ds, label, k, "E" if ds.attrs.get("mode") == "compression" else "G")


def periodic_cell_plot(ax, ds, label, k):
    tail = f" ({label})" if label else ""
    if "storage_modulus" in ds:
        w = ds.omega.values
        for name, mark, c in (("storage_modulus", "o", 2 * k), ("loss_modulus", "s", 2 * k + 1)):
            sym = "G′" if name == "storage_modulus" else "G″"
            ax.loglog(w, ds[name], mark, color=f"C{c}", label=f"{sym} cell{tail}")
            ax.loglog(w, ds[f"{name}_predicted"], "-", color=f"C{c}",
                      label=f"{sym} C66 × law{tail}")
        ax.set_xlabel("ω [rad/s]")
        ax.set_ylabel("G′, G″ [Pa]")
        return
    names = [n for n in CELL_FACTORS if n in ds]
    x = np.arange(len(names)) + 0.1 * k
    ax.plot(x, [float(ds[n]) for n in names], "o", color=f"C{k}", label=f"cell{tail}")
    ax.plot(x, [_number(ds, f"{n}_oracle") for n in names], "x", color=f"C{k}", ms=10,
            label=f"oracle{tail}")
    ax.set_xticks(np.arange(len(names)), [n.replace("_", " ") for n in names], fontsize=8)
    ax.set_ylabel("factor per unit law modulus [1]")


def _against_time(ax, ds, label, k, measured, exact, unit):
    tail = f" ({label})" if label else ""
    t = ds["time"].values
    ax.plot(t, ds[measured], "o", ms=3, color=f"C{k}", label=f"{measured}{tail}")
    if exact in ds:
        ax.plot(t, ds[exact], "-", color=f"C{k}", label=f"{exact}{tail}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"{measured} [{unit}]")


def extrusion_plot(ax, ds, label, k):
    _against_time(ax, ds, label, k, "stress", "stress_predicted", "Pa")


def gravity_flow_plot(ax, ds, label, k):
    _against_time(ax, ds, label, k, "settlement", "settlement_predicted", "m")


def free_vibration_plot(ax, ds, label, k):
    _against_time(ax, ds, label, k, "mean_bond_strain", "", "1")


def size_convergence_plot(ax, ds, label, k):
    tail = f" ({label})" if label else ""
    d = ds["diameter"].values
    ax.semilogx(d, ds["modulus"], "o-", color=f"C{k}", label=f"σ/ε{tail}")
    if np.isfinite(ds["modulus_analytic"].values).any():
        ax.semilogx(d, ds["modulus_analytic"], "x", color=f"C{k}", label=f"analytic{tail}")
    ax.set_xlabel("d [m]")
    ax.set_ylabel("σ/ε [Pa]")


PLOTS = {"oscillatory_shear": rheometer_plot, "periodic_cell": periodic_cell_plot,
         "extrusion": extrusion_plot, "gravity_flow": gravity_flow_plot,
         "free_vibration": free_vibration_plot, "size_convergence": size_convergence_plot}


def nothing_to_plot(ds) -> str | None:
    """Why the record has nothing to plot (a run stopped before its first point), or None."""
    runner = ds.attrs.get("scene_runner")
    if runner not in PLOTS:
        return f"no plot for runner {runner!r}"
    if runner == "oscillatory_shear" and ds.sizes.get("omega", 0) == 0:
        return "no frequency in the record"
    if "time" in ds.dims and ds.sizes["time"] == 0:
        return "no sample in the record"
    if runner == "size_convergence" and ds.sizes.get("particles", 0) == 0:
        return "no resolution in the record"
    return None


def plot_record(ds, path):
    """The PNG of the record (every sweep combination on one axes); returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    draw = PLOTS[ds.attrs.get("scene_runner")]
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for k, (label, point) in enumerate(sweep_points(ds)):
        draw(ax, point, label, k)
    ax.set_title(f"{ds.attrs.get('scene_name', '')} ({ds.attrs.get('scene_runner', '')}): "
                 f"law {ds.attrs.get('law', '')}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
