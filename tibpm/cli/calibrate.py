"""``tibpm calibrate DATA --law LAW``: fit a bond law to oscillatory rheometer data (G′, G″
[Pa] against ω [rad/s]) and write the bond-law parameter file, a JSON summary or a plot.

The written bond law is the fitted material law / β; by default β is the bulk shear factor of
the packaged rheometer's packing made fully periodic (``--factor bulk``, ``--factor-scene``),
the material's own factor, so the parameters transfer to any geometry (results/transfer.md);
``--factor slab`` (or ``--beta-from RECORD``) takes the slab's β with its plates' boundary layer
(−10 % in the bulk for the default 6-layer slab), ``--factor none`` β = 1. Exit codes: 0 done,
1 a file that could not be written, 2 bad data or options, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from typing import Any, Sequence

import numpy as np

from tibpm.analysis.fit_arms import MAX_ARMS
from tibpm.analysis.fit_common import CalibrationError, FitResult, _json_safe
from tibpm.analysis.shift import SHIFT_MODELS
from tibpm.analysis.frequency_fit import (fit_data, fit_ranges, fitter_options, parse_ranges,
                                          split_ranges)
from tibpm.cli.arguments import Parser, arms_count, parse_args, positive_float, positive_int
from tibpm.cli.calibrate_options import (CONVENTION, add_factor_options,  # noqa: F401
                                         add_interval_options, check_output_path, factor_of,
                                         interval_meta_entries)
from tibpm.laws.registry import law_class, law_names
from tibpm.laws.scaling import scale_params

PROG = "tibpm calibrate"
#: the batch options (several files, tibpm.cli.calibrate_batch), listed by ``--help``
BATCH_HELP = """several files (a batch: one fit per file as Dask tasks):
  tibpm calibrate FILES... --law LAW [fit options] [batch options]
  --workers N          local Dask workers
  --scheduler ADDRESS  a running Dask scheduler instead
  --out-dir DIR        STEM.toml, STEM.json and calibration_table.csv (default calibrated)
  --retries N          retries of a failed file (default 2)
  --timeout S          seconds allowed per file
  --quiet              no progress lines
  (--out, --plot and --json take one file only)"""


def build_parser() -> Parser:
    """The parser of ``tibpm calibrate DATA [fit options]`` (one data file)."""
    p = Parser(prog=PROG,
               description="Fit a bond law (any registered law: generalized Maxwell and "
                           "Burgers by variable projection, the others by a least-squares fit "
                           "of their closed-form G*) to oscillatory rheometer data (G', G'' "
                           "against omega) and write the bond-law parameters.",
               epilog=BATCH_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("data", metavar="DATA", nargs="+",
                   help="CSV/whitespace table, RepTate .tts/.osc, or a tibpm rheometer record "
                        ".nc; with --shift one file per temperature")
    add_fit_options(p)
    return p


def add_fit_options(p: argparse.ArgumentParser) -> None:
    """Add every option of ``tibpm calibrate`` but the data file to ``p``."""
    p.add_argument("--law", choices=law_names(),
                   help="the law fitted (needed for oscillatory data; time-domain data, "
                        "recognised by their columns, are fitted by maxwell arms as "
                        "tibpm calibrate-time does)")
    p.add_argument("--arms", type=arms_count, default=None,
                   help="maxwell: number of arms, or 'auto' (default auto)")
    p.add_argument("--max-arms", type=positive_int, default=MAX_ARMS,
                   help=f"largest arm count tried by --arms auto (default {MAX_ARMS})")
    p.add_argument("--auto-rtol", type=float, default=0.1,
                   help="--arms auto: N is enough when RMSD(N) - RMSD(N+1) <= "
                        "max(auto-atol, auto-rtol * RMSD(N+1)) (default 0.1)")
    p.add_argument("--auto-atol", type=float, default=0.02,
                   help="--arms auto: absolute tolerance in RMSD percentage points (default 0.02)")
    p.add_argument("--no-k-e", action="store_true", help="maxwell: no parallel spring (k_e = 0)")
    p.add_argument("--omega-min", type=positive_float, metavar="W",
                   help="use only data with omega >= W [rad/s]")
    p.add_argument("--omega-max", type=positive_float, metavar="W",
                   help="use only data with omega <= W [rad/s]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--split", type=positive_int, metavar="K",
                   help="also fit K sub-ranges of consecutive points (nearly equal counts)")
    g.add_argument("--ranges", metavar="LIST",
                   help="also fit these sub-ranges [rad/s], e.g. '0.6-1.9,2.7-8.1'")
    add_factor_options(p)
    add_interval_options(p)
    p.add_argument("--out", metavar="PARAMS.toml",
                   help="write the bond-law parameter file (with sub-ranges also "
                        "STEM_range<i>.toml per range)")
    p.add_argument("--plot", metavar="PNG", help="plot data and fit (log-log)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    p.add_argument("--spectrum", nargs="?", const="", metavar="SPEC.json",
                   help="also the Tikhonov-regularised relaxation spectrum H(tau) (lambda by "
                        "GCV) and the number of Maxwell arms by --criterion: printed, written "
                        "to SPEC.json if named, drawn to STEM_spectrum.png with --plot")
    p.add_argument("--criterion", choices=("bic", "aic"), default="bic",
                   help="information criterion of the arm count of --spectrum (default bic)")
    p.add_argument("--drop-bad", action="store_true",
                   help="drop bad data rows with a warning instead of failing")
    p.add_argument("--omega-unit", choices=("rad/s", "Hz"),
                   help="unit of the frequency column (overrides the header)")
    p.add_argument("--modulus-unit", choices=("Pa", "kPa", "MPa", "GPa"),
                   help="unit of the moduli columns (overrides the header)")
    p.add_argument("--starts", type=int, default=8,
                   help="maxwell and laws without a specialised fitter: random starts besides "
                        "the deterministic ones (default 8)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0)")
    m = p.add_argument_group("master curve (one file per temperature, or one file with a "
                             "temperature column or one block per temperature)")
    m.add_argument("--shift", choices=SHIFT_MODELS,
                   help="shift the files' sweeps to --t-ref: a_T free, WLF or Arrhenius; the "
                        "law is fitted to the master curve")
    m.add_argument("--temperatures", metavar="LIST",
                   help="the files' (or one file's blocks') temperatures, e.g. "
                        "'140,150,160,170' (--temperature-unit); not with a temperature "
                        "column")
    m.add_argument("--t-ref", type=float, metavar="T", help="reference temperature")
    m.add_argument("--temperature-unit", choices=("C", "K"), default="C",
                   help="unit of --temperatures, --t-ref and of a temperature column "
                        "whose header names none (default C: degrees Celsius)")
    m.add_argument("--vertical", action="store_true", help="also fit a vertical shift b_T")


# --------------------------------------------------------------------------- report text

def _fmt(x: float) -> str:
    if x is None or not np.isfinite(x):
        return str(x)
    return f"{x:.5g}"


def _describe(res: FitResult, title: str) -> list[str]:
    lines = [title]
    if res.arms is not None:
        lines.append(f"  {'arm':>3}  {'k [Pa]':>12} {'± se':>10}  {'mu [Pa s]':>12} {'± se':>10}"
                     f"  {'tau [s]':>10}  flags")
        p, s = res.params, res.standard_errors
        for i, (k, mu) in enumerate(zip(p["k"], p["mu"])):
            lines.append(f"  {i + 1:>3}  {_fmt(k):>12} {_fmt(s['k'][i]):>10}  {_fmt(mu):>12} "
                         f"{_fmt(s['mu'][i]):>10}  {_fmt(mu / k):>10}  "
                         f"{','.join(res.arm_flags[i]) if res.arm_flags else ''}")
        lines.append(f"  k_e = {_fmt(p['k_e'])} Pa ± {_fmt(s['k_e'])}")
    else:
        for key, unit, value, se in _entries(res):
            lines.append(f"  {key:5s} = {_fmt(value):>12} {unit:5s} ± {_fmt(se)}")
    lines.append(f"  RMSD G' {res.rmsd_storage_pct:.3g} %, G'' {res.rmsd_loss_pct:.3g} %, "
                 f"overall {res.rmsd_pct:.3g} %  ({res.n_points} points, "
                 f"omega {res.omega_range[0]:.4g}-{res.omega_range[1]:.4g} rad/s)")
    w10 = 10.0
    lines.append(f"  eta0 = {_fmt(res.zero_shear_viscosity)} Pa s;  mu'(10 rad/s) = "
                 f"{_fmt(float(res.dynamic_viscosity(w10)))} Pa s")
    bands = _bands(res)
    for est, label in ((bands, "Jacobian covariance"),
                       ((bands or {}).get("bootstrap"), "bootstrap")):
        if est:
            e, m = est["zero_shear_viscosity"], est["mu_10"]
            lines.append(f"  {100 * est['level']:g} % intervals ({label}): eta0 "
                         f"{_fmt(e['low'])}-{_fmt(e['high'])} Pa s;  mu'(10) "
                         f"{_fmt(m['low'])}-{_fmt(m['high'])} Pa s")
    for f in res.flags:
        lines.append(f"  note: {f}")
    return lines


_RG1, _RG2 = "RMSD G'", "RMSD G''"


def _bands(res: FitResult, bootstrap: int = 0, seed: int = 0,
           kind: str = "residuals") -> dict[str, Any] | None:
    """The 95 % bands of ``res`` at its data's ω (:mod:`tibpm.analysis.uncertainty`), None
    where the data leave no degree of freedom for the noise; with ``bootstrap`` N also
    ``["bootstrap"]``, the same from N refits to resampled data points. Computed once per fit
    (kept on ``res``)."""
    from tibpm.analysis.uncertainty import (frequency_bootstrap, interval_meta,
                                            parameter_covariance, prediction_bands)

    if "_bands" in res.__dict__:
        cached = res.__dict__["_bands"]
        if cached is None or not bootstrap or "bootstrap" in cached:
            return cached
    cov = parameter_covariance(res.law, res.params, res.omega, res.storage, res.loss)
    if cov.dof <= 0:
        res.__dict__["_bands"] = None
        return None

    def with_parameters(est):
        b = prediction_bands(est, res.omega)
        b["parameters"] = {k: {"value": v, "low": lo, "high": hi} for k, (v, lo, hi)
                           in est.parameter_intervals().items()}
        return b

    bands = with_parameters(cov)
    bands["covariance"] = interval_meta(cov)
    if bootstrap:
        bands["bootstrap"] = with_parameters(frequency_bootstrap(
            res.law, res.params, res.omega, res.storage, res.loss, bootstrap, seed,
            kind=kind))
    res.__dict__["_bands"] = bands
    return bands


def _entries(res: FitResult) -> list[tuple[str, str, float, float]]:
    """(key, unit, value, standard error) of every fitted number, in the law's schema order
    (a list parameter as key[i]); units written "Pa s" for Pa·s."""
    out = []
    for p in law_class(res.law).parameters:
        unit = p.unit.replace("·", " ")
        vals, ses = res.params[p.name], res.standard_errors[p.name]
        if p.vector:
            out += [(f"{p.name}[{i}]", unit, v, e) for i, (v, e) in enumerate(zip(vals, ses))]
        else:
            out.append((p.name, unit, vals, ses))
    return out


def _range_table(results: list[tuple[str, FitResult]]) -> list[str]:
    if results[0][1].arms is None:  # one column per number: viscosities first (the seed's order)
        cols = sorted(_entries(results[0][1]), key=lambda e: e[1] != "Pa s")
        head = f"  {'omega range [rad/s]':>22} " + " ".join(
            f"{f'{key} [{unit}]':>12}" for key, unit, _, _ in cols) + f" {_RG1:>8} {_RG2:>8}"
        rows = [head]
        for label, r in results:
            vals = {key: v for key, _, v, _ in _entries(r)}
            rows.append(f"  {label:>22} " + " ".join(f"{_fmt(vals[c[0]]):>12}" for c in cols)
                        + f" {r.rmsd_storage_pct:7.3g}% {r.rmsd_loss_pct:7.3g}%")
        return rows
    rows = [f"  {'omega range [rad/s]':>22} {'arms':>4} {'eta0 [Pa s]':>12} {_RG1:>8} "
            f"{_RG2:>8}"]
    for label, r in results:
        rows.append(f"  {label:>22} {r.arms:>4} {_fmt(r.zero_shear_viscosity):>12} "
                    f"{r.rmsd_storage_pct:7.3g}% {r.rmsd_loss_pct:7.3g}%")
    return rows


# --------------------------------------------------------------------------- files and factor

def _range_path(out: str, i: int) -> str:
    stem, ext = os.path.splitext(out)
    return f"{stem}_range{i}{ext or '.toml'}"


def _write(path: str, res: FitResult, beta: float, source: str, argv: Sequence[str],
           label: str | None = None, beta_kind: str = "given",
           extra: dict | None = None) -> None:
    from tibpm.io.paramfile import write_params

    bond = scale_params(res.law, res.params, beta)
    meta = {
        "source": os.path.abspath(source),
        "beta": beta,
        "beta_kind": beta_kind,
        "convention": CONVENTION,
        "beta_note": ("bond-law parameters = fitted material law / beta" if beta != 1.0 else
                      "beta = 1: no micro-macro factor given, parameters are the fitted material law"),
        "omega_min": res.omega_range[0],
        "omega_max": res.omega_range[1],
        "n_points": res.n_points,
        "rmsd_storage_pct": res.rmsd_storage_pct,
        "rmsd_loss_pct": res.rmsd_loss_pct,
        "rmsd_pct": res.rmsd_pct,
        "zero_shear_viscosity_material": res.zero_shear_viscosity,
        "material_params": res.params,
    }
    meta.update(interval_meta_entries(_bands(res)))
    if label:
        meta["range"] = label
    meta.update(extra or {})
    cmd = "tibpm calibrate " + " ".join(argv)
    write_params(path, res.law, bond, meta, comment=f"written by {cmd}")


# --------------------------------------------------------------------------- run

def time_domain_data(path: str):
    """The :class:`tibpm.analysis.time_domain.TimeData` of ``path`` when it is a time-domain
    table (time with G(t), E(t), J(t) or a force), else None."""
    from tibpm.analysis.time_domain import read_time_data

    if os.path.splitext(path)[1].lower() in (".nc", ".tts", ".osc"):
        return None
    try:
        return read_time_data(path)
    except (ValueError, OSError, UnicodeError):
        return None  # not a time-domain table: read_rheo says what it is


#: calibrate's options that have no meaning for time-domain data (its attribute, its option)
_FREQUENCY_ONLY = (("omega_min", "--omega-min"), ("omega_max", "--omega-max"),
                   ("split", "--split"), ("ranges", "--ranges"), ("plot", "--plot"),
                   ("spectrum", "--spectrum"), ("omega_unit", "--omega-unit"),
                   ("modulus_unit", "--modulus-unit"), ("drop_bad", "--drop-bad"))


def _run_time_domain(args, data) -> int:
    """A time-domain file given to ``tibpm calibrate``: fitted by ``tibpm calibrate-time``
    with the options both share (--arms, --no-k-e, the factor options, --bootstrap, --out,
    --json), so the same file gives the same bond law through either command."""
    from tibpm.analysis.time_domain import FITTED_LAW
    from tibpm.cli.calibrate_time import main as calibrate_time

    path = args.data[0]
    if args.law not in (None, FITTED_LAW):
        raise CalibrationError(f"{path}: time-domain data ({data.kind}) are fitted by "
                               f"generalized Maxwell arms: --law maxwell (or no --law), not "
                               f"--law {args.law}")
    if data.kind == "force":
        raise CalibrationError(f"{path}: a force curve needs the sample's geometry: fit it "
                               f"with tibpm calibrate-time {path} --height H --area A "
                               "(same --factor rule)")
    for attr, option in _FREQUENCY_ONLY:
        if getattr(args, attr) not in (None, False):
            raise CalibrationError(f"{option} applies to oscillatory data, not to {path} "
                                   f"(time-domain data: {data.kind})")
    argv = [path]
    if args.arms is not None:
        argv += ["--arms", str(args.arms)]
    if args.no_k_e:
        argv.append("--no-k-e")
    for attr, option in (("factor", "--factor"), ("beta", "--beta"),
                         ("beta_from", "--beta-from")):
        if getattr(args, attr) is not None:
            argv += [option, str(getattr(args, attr))]
    argv += ["--factor-scene", args.factor_scene]
    if args.bootstrap:
        argv += ["--bootstrap", str(args.bootstrap), "--bootstrap-kind", args.bootstrap_kind]
    if args.out:
        argv += ["--out", args.out]
    if args.json:
        argv.append("--json")
    return calibrate_time(argv)


def refuse_time_domain(path: str) -> None:
    """Refuse a time-domain table (time with G(t), E(t), J(t) or a force) given to
    ``tibpm calibrate``, pointing to ``tibpm calibrate-time``."""
    from tibpm.analysis.time_domain import read_time_data

    if os.path.splitext(path)[1].lower() in (".nc", ".tts", ".osc"):
        return
    try:
        data = read_time_data(path)
    except (ValueError, OSError, UnicodeError):
        return  # not a time-domain table: read_rheo says what it is
    raise CalibrationError(f"{path}: time-domain data ({data.kind}, {data.time.size} rows), "
                           f"not an oscillatory sweep: fit it with "
                           f"tibpm calibrate-time {path} (same --factor rule)")


#: rows of a temperature column within this many K of their neighbour are one sweep
TEMPERATURE_GAP_K = 1.0


def _temperatures_k(args, count: int, what: str) -> tuple[list[float], float]:
    """(--temperatures, --t-ref) in K, checked against the ``count`` sweeps (``what``: "file",
    "block")."""
    offset = 273.15 if args.temperature_unit == "C" else 0.0
    if args.t_ref is None:
        raise CalibrationError("--shift needs --t-ref (the reference temperature)")
    if args.temperatures is None:
        raise CalibrationError(f"--shift needs --temperatures (one per {what}) and --t-ref, "
                               "or one file with a temperature column")
    try:
        temps = [float(x) + offset for x in args.temperatures.split(",") if x.strip()]
    except ValueError:
        raise CalibrationError(f"--temperatures {args.temperatures!r}: expected numbers "
                               "separated by commas") from None
    if len(temps) != count:
        raise CalibrationError(f"--temperatures {args.temperatures!r}: {len(temps)} value(s) "
                               f"for {count} {what}(s)")
    return temps, args.t_ref + offset


def _group_temperatures(temp: np.ndarray, path: str) -> list[np.ndarray]:
    """Row indices of each sweep of a temperature column [K] (m,): sorted temperatures split
    where neighbours are more than TEMPERATURE_GAP_K apart."""
    if np.any(np.isnan(temp)):
        i = int(np.argmax(np.isnan(temp)))
        raise CalibrationError(f"{path}: {int(np.isnan(temp).sum())} row(s) without a "
                               f"temperature (the first at data row {i + 1} by omega): every "
                               "row of a master-curve file needs one")
    order = np.argsort(temp, kind="stable")
    cut = np.flatnonzero(np.diff(temp[order]) > TEMPERATURE_GAP_K) + 1
    return [np.sort(g) for g in np.split(order, cut)]


def _one_file_sweeps(args, path):
    """(data, [(T K, ω, G′, G″)], T_ref K) of one --shift file: a temperature column (rows
    grouped by temperature; --t-ref within 0.5 K of a sweep's mean is that sweep), else its
    blocks (TRIOS steps) with --temperatures one per block."""
    data, w, gp, gpp, sel = _data(args, path, with_selection=True)
    offset = 273.15 if args.temperature_unit == "C" else 0.0
    if data.temperature is not None:
        if args.temperatures is not None:
            raise CalibrationError(f"{path} has a temperature column "
                                   f"({data.meta.get('temperature_unit')}): drop --temperatures")
        if args.t_ref is None:
            raise CalibrationError("--shift needs --t-ref (the reference temperature)")
        t_ref = args.t_ref + offset
        temp = data.temperature[sel]
        groups = _group_temperatures(temp, path)
        temps = [float(np.mean(temp[g])) for g in groups]
        near = [i for i, t in enumerate(temps) if abs(t - t_ref) <= 0.5]
        if near:
            temps[near[0]] = t_ref
        return data, [(t, w[g], gp[g], gpp[g]) for t, g in zip(temps, groups)], t_ref
    block = np.asarray(data.meta.get("row_block", np.zeros(data.omega.size)), int)[sel]
    numbers = np.unique(block)
    if numbers.size < 2:
        raise CalibrationError(f"{path}: one sweep (no temperature column, one block): a "
                               "master curve needs a temperature column, one block per "
                               "temperature with --temperatures, or one file per temperature")
    temps, t_ref = _temperatures_k(args, numbers.size, "block")
    return data, [(t, w[block == b], gp[block == b], gpp[block == b])
                  for t, b in zip(temps, numbers)], t_ref


def _master(args):
    """(shift result, data of the first file, master ω, G′, G″) of the --shift files: one
    file per temperature (--temperatures), or one file with a temperature column or one
    block per temperature."""
    from tibpm.analysis.shift import shift_to_master

    if len(args.data) == 1:
        first, sweeps, t_ref = _one_file_sweeps(args, args.data[0])
    else:
        temps, t_ref = _temperatures_k(args, len(args.data), "file")
        sweeps, first = [], None
        for path, temp in zip(args.data, temps):
            data, w, gp, gpp = _data(args, path)
            first = first or data
            sweeps.append((temp, w, gp, gpp))
    res = shift_to_master(sweeps, t_ref, model=args.shift, vertical=args.vertical)
    return res, first, res.omega, res.storage, res.loss


def _shift_lines(res, unit: str) -> list[str]:
    offset = 273.15 if unit == "C" else 0.0
    lines = [f"shift to T_ref = {res.t_ref - offset:g} {unit} ({res.model}"
             + (", " + ", ".join(f"{k} = {_fmt(v)} ± {_fmt(res.model_sd[k])}"
                                 for k, v in res.model_params.items()) if res.model_params else "")
             + f"; RMS of ln G {res.rms_log:.3g}):",
             f"  {'T [' + unit + ']':>8}  {'a_T':>10} {'± %':>6}  {'b_T':>8} {'± %':>6}"]
    for t, la, sa, lb, sb in zip(res.temperatures, res.log10_a, res.log10_a_sd, res.log10_b,
                                 res.log10_b_sd):
        lines.append(f"  {t - offset:8.4g}  {10 ** la:10.4g} {100 * np.log(10) * sa:6.2g}  "
                     f"{10 ** lb:8.4g} {100 * np.log(10) * sb:6.2g}")
    return lines


def _data(args, path, with_selection: bool = False):
    """(data as read, ω, G′, G″ within the --omega-min/--omega-max limits) of ``path`` (and the
    rows kept, a boolean mask, ``with_selection``)."""
    from tibpm.analysis.data_doubts import data_doubts
    from tibpm.analysis.rheodata import read_rheo

    data = read_rheo(path, omega_unit=args.omega_unit, modulus_unit=args.modulus_unit,
                     drop_bad=args.drop_bad, temperature_unit=args.temperature_unit)
    for text in data_doubts(data):
        warnings.warn(text, UserWarning, stacklevel=3)
    w, gp, gpp = data.omega, data.storage, data.loss
    sel = np.ones(w.size, bool)
    if args.omega_min is not None:
        sel &= w >= args.omega_min
    if args.omega_max is not None:
        sel &= w <= args.omega_max
    if not np.any(sel):
        raise CalibrationError(f"{path}: no data point within the omega limits")
    if with_selection:
        return data, w[sel], gp[sel], gpp[sel], sel
    return data, w[sel], gp[sel], gpp[sel]


def _fit_options(args) -> dict[str, Any]:
    """The fitters' keyword options (each fitter takes those it knows)."""
    return {"arms": "auto" if args.arms is None else args.arms, "fit_k_e": not args.no_k_e,
            "max_arms": args.max_arms, "auto_rtol": args.auto_rtol,
            "auto_atol_pct": args.auto_atol, "n_starts": max(args.starts, 0), "seed": args.seed}


def _fit(args, w, gp, gpp, kwargs) -> FitResult:
    """The full-range fit; its errors name the data file."""
    try:
        return fit_data(args.law, w, gp, gpp, **kwargs)
    except CalibrationError as exc:
        raise CalibrationError(f"{args.data}: {exc}") from None


def _sub_fits(args, w, gp, gpp, kwargs) -> list[tuple[str, FitResult]]:
    """(label, fit) of every --split or --ranges sub-range."""
    if args.split is not None:
        ranges = split_ranges(w, args.split)
    elif args.ranges is not None:
        ranges = parse_ranges(args.ranges)
    else:
        return []
    try:
        res = fit_ranges(w, gp, gpp, args.law, ranges, **kwargs)
    except CalibrationError as exc:
        raise CalibrationError(f"{args.data}: {exc}") from None
    return [(f"{r.omega_range[0]:.4g}-{r.omega_range[1]:.4g}", r) for r in res]


def _json_summary(args, full, subs, beta, beta_kind, written) -> str:
    d = full.to_dict()
    d["source"] = args.data
    d["beta"] = beta
    d["beta_kind"] = beta_kind
    d["bond_params"] = scale_params(full.law, full.params, beta)
    d["uncertainty"] = _bands(full)
    if subs:
        d["ranges"] = []
        for label, r in subs:
            rd = r.to_dict()
            rd["bond_params"] = scale_params(r.law, r.params, beta)
            d["ranges"].append(rd)
    d["written"] = written
    return json.dumps(_json_safe(d), indent=1)


def _text_report(args, data, full, subs, beta, beta_kind, written) -> str:
    lines = _describe(full, f"tibpm calibrate: {args.data}: {full.law}"
                            + (f", {full.arms} arm(s)" if full.arms is not None else ""))
    if subs:
        lines.append("")
        lines.append("sub-range fits:")
        lines.extend(_range_table([(f"all {full.omega_range[0]:.4g}-{full.omega_range[1]:.4g}",
                                    full)] + subs))
    if data.micro_macro_factor is not None and args.beta is None and args.beta_from is None:
        lines.append(f"note: {args.data} holds micro_macro_factor = {data.micro_macro_factor:g} "
                     f"(its slab beta); pass --beta-from {args.data} to use it instead")
    if beta != 1.0:
        lines.append(f"bond law = fitted law / beta, beta = {beta:g} ({beta_kind})")
    for pth in written:
        lines.append(f"wrote {pth}")
    if args.plot:
        lines.append(f"wrote {args.plot}")
    return "\n".join(lines)


def _run(args, argv: Sequence[str]) -> int:
    from tibpm.analysis.data_doubts import fit_doubt

    if args.shift is None and len(args.data) == 1:
        timed = time_domain_data(args.data[0])
        if timed is not None:
            return _run_time_domain(args, timed)
    if args.law is None:
        raise CalibrationError(f"--law is required for oscillatory data (one of "
                               f"{', '.join(law_names())})")
    if "arms" not in fitter_options(args.law) and (args.arms is not None or args.no_k_e):
        raise CalibrationError(f"--arms and --no-k-e apply to a fit by Maxwell arms "
                               f"(--law maxwell), not to --law {args.law}")
    check_output_path("--out", args.out)
    check_output_path("--plot", args.plot)
    check_output_path("--spectrum", args.spectrum or None)
    for path in args.data:
        refuse_time_domain(path)
    shift = None
    if args.shift is not None:
        shift, data, w, gp, gpp = _master(args)
        args.data = f"master curve of {', '.join(args.data)}"
    elif len(args.data) > 1:
        raise CalibrationError(f"{len(args.data)} files: several files are a batch "
                               "(--workers N) or a master curve (--shift)")
    else:
        args.data = args.data[0]
        data, w, gp, gpp = _data(args, args.data)
    beta, beta_kind = factor_of(args)
    kwargs = _fit_options(args)
    full = _fit(args, w, gp, gpp, kwargs)
    _bands(full, args.bootstrap, args.seed, args.bootstrap_kind)
    doubt = fit_doubt(full, "full-range fit")
    if doubt:
        warnings.warn(doubt, UserWarning, stacklevel=2)
    subs = _sub_fits(args, w, gp, gpp, kwargs)
    written = []
    spectrum = _spectrum(args, w, gp, gpp) if args.spectrum is not None else None
    if spectrum is not None and args.spectrum:
        with open(args.spectrum, "w") as fh:
            json.dump(_json_safe(spectrum), fh, indent=1)
        written.append(args.spectrum)
    if args.out:
        _write(args.out, full, beta, args.data, argv, beta_kind=beta_kind,
               extra={"shift": _json_safe(shift.to_dict())} if shift is not None else None)
        written.append(args.out)
        for i, (label, r) in enumerate(subs, 1):
            pth = _range_path(args.out, i)
            _write(pth, r, beta, args.data, argv, label=label, beta_kind=beta_kind)
            written.append(pth)
    if args.plot:
        from tibpm.analysis.calibration_plot import plot_fit

        plot_fit(args.plot, full, subs, f"{os.path.basename(args.data)}: {args.law}, "
                                        f"RMSD {full.rmsd_pct:.3g} %", bands=_bands(full))
        if spectrum is not None:
            from tibpm.analysis.calibration_plot import plot_spectrum

            stem, ext = os.path.splitext(args.plot)
            plot_spectrum(f"{stem}_spectrum{ext or '.png'}", spectrum, full,
                          f"{os.path.basename(args.data)}: H(tau), lambda by GCV")
            written.append(f"{stem}_spectrum{ext or '.png'}")
    if args.json:
        summary = json.loads(_json_summary(args, full, subs, beta, beta_kind, written))
        if spectrum is not None:
            summary["spectrum"] = _json_safe(spectrum)
        if shift is not None:
            summary["shift"] = _json_safe(shift.to_dict())
        print(json.dumps(summary, indent=1))
    else:
        if shift is not None:
            print("\n".join(_shift_lines(shift, args.temperature_unit)))
        if spectrum is not None:
            print("\n".join(_spectrum_lines(spectrum)))
        print(_text_report(args, data, full, subs, beta, beta_kind, written))
    return 0


def _spectrum(args, w, gp, gpp) -> dict[str, Any]:
    """The spectrum of the data and the arm count by --criterion, as one JSON-ready dict
    (:mod:`tibpm.analysis.spectrum`)."""
    from tibpm.analysis.spectrum import arm_count_criterion, relaxation_spectrum

    d = relaxation_spectrum(w, gp, gpp, fit_g_e=not args.no_k_e).to_dict()
    count = arm_count_criterion(w, gp, gpp, max_arms=args.max_arms, criterion=args.criterion,
                                fit_k_e=not args.no_k_e, n_starts=min(max(args.starts, 0), 4),
                                seed=args.seed)
    count.pop("fits")
    d["arm_count"] = count
    return d


def _spectrum_lines(spec: dict[str, Any]) -> list[str]:
    count = spec["arm_count"]
    crit = count["criterion"].upper()
    lines = [f"relaxation spectrum H(tau): {len(spec['tau_s'])} relaxation times "
             f"{spec['tau_s'][0]:.3g}-{spec['tau_s'][-1]:.3g} s, lambda = {spec['lambda']:.3g} "
             f"(GCV), RMSD {spec['rmsd_pct']:.3g} %; peaks at tau = "
             + (", ".join(f"{t:.4g}" for t in spec["peaks_tau_s"]) or "none") + " s",
             f"arm count by {crit} (RSS floored at relative resolution {count['resolution']:g}):",
             f"  {'arms':>4} {'RMSD %':>10} {'AIC':>10} {'BIC':>10}"]
    for row in count["table"]:
        lines.append(f"  {row['arms_tried']:>4} {row['rmsd_pct']:10.4g} {row['aic']:10.2f} "
                     f"{row['bic']:10.2f}" + ("" if row["arms"] == row["arms_tried"] else
                                              f"  ({row['arms']} arms left)"))
    lines.append(f"  recommended: {count['recommended']} arm(s) (smallest {crit}); "
                 f"--arms {count['recommended']}")
    return lines


def main(argv: list[str] | None = None) -> int:
    """``tibpm calibrate`` of one data file; returns the exit status (0 ok, 2 bad data or
    options, 1 a file that could not be written, 130 interrupted)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args, status = parse_args(build_parser(), argv)
    if args is None:
        return status
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rc = _run(args, argv)
        except (ValueError, OSError, KeyboardInterrupt) as exc:
            # bad data or options (CalibrationError, RheoDataError, ParamFileError): 2; a file
            # that could not be written: 1; Ctrl-C: 130 (README: "Exit codes")
            rc = 130 if isinstance(exc, KeyboardInterrupt) else 2 if isinstance(
                exc, ValueError) else 1
            msg = "interrupted (Ctrl-C)" if rc == 130 else str(exc)
            for wmsg in caught:
                print(f"tibpm calibrate: warning: {wmsg.message}", file=sys.stderr)
            caught.clear()
            print(f"tibpm calibrate: error: {msg}", file=sys.stderr)
        for wmsg in caught:
            print(f"tibpm calibrate: warning: {wmsg.message}", file=sys.stderr)
    return rc
