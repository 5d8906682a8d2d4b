"""Fit bond laws to oscillatory data; ``tibpm calibrate`` (no Taichi).

The cost is the seed's, Σ_i [(G'_model/G'_i − 1)² + (G''_model/G''_i − 1)²], over the m data
points; RMSDs are reported in % as sqrt(mean((G'_model/G' − 1)²)) · 100 (and the same for G'',
and over both together).

The fitters: generalized Maxwell and Burgers by variable projection on Maxwell arms
(:mod:`tibpm.analysis.fit_arms`); every other registered law by the generic least-squares fit of
its closed-form G* (:mod:`tibpm.analysis.fit_generic`). Their result and shared basics:
:mod:`tibpm.analysis.fit_common`.

The written bond law is the fitted material law / β; by default β is the bulk shear factor of
the packaged rheometer's packing made fully periodic (``--factor bulk``, ``--factor-scene``),
the material's own factor, so the parameters transfer to any geometry (results/transfer.md);
``--factor slab`` (or ``--beta-from RECORD``) takes the slab's β with its plates' boundary layer
(−10 % in the bulk for the default 6-layer slab), ``--factor none`` β = 1.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from typing import Any, Sequence

import numpy as np

from tibpm.analysis.fit_arms import (  # noqa: F401  (re-exported)
    MAX_ARMS,
    _bounds,
    _Projection,
    _spectrum_start,
    fit_burgers,
    fit_maxwell,
)
from tibpm.analysis.fit_common import (  # noqa: F401  (re-exported)
    CalibrationError,
    FitResult,
    _check_data,
    _json_safe,
    residuals,
    rmsd_pct,
)
from tibpm.analysis.fit_generic import fit_law
from tibpm.laws import BurgersLaw, MaxwellLaw
from tibpm.laws.registry import check_params, law_class, law_names

__all__ = [
    "CalibrationError",
    "FitResult",
    "fit_maxwell",
    "fit_burgers",
    "fit_law",
    "fit_ranges",
    "split_ranges",
    "parse_ranges",
    "select_range",
    "scale_params",
    "residuals",
    "rmsd_pct",
    "main",
]

# --------------------------------------------------------------------------- ranges & scaling


def split_ranges(omega: Any, k: int) -> list[tuple[float, float]]:
    """Split the sorted data into ``k`` runs of consecutive points of nearly equal counts.

    Returns [(ω_first, ω_last), ...] [rad/s] of each run, like the seed's sub-range table.
    """
    w = np.sort(np.asarray(omega, dtype=float).ravel())
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise CalibrationError(f"split must be a positive integer, got {k!r}")
    if k > w.size:
        raise CalibrationError(f"cannot split {w.size} points into {k} ranges")
    return [(float(p[0]), float(p[-1])) for p in np.array_split(w, k)]


def parse_ranges(text: str) -> list[tuple[float, float]]:
    """Parse "0.6-1.9,2.7-8.1" (also "1e-1:2e0") into [(0.6, 1.9), (2.7, 8.1)] [rad/s]."""
    import re

    out = []
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            continue
        parts = re.split(r"(?<![eE])-|:|\.\.(?=\d)", item)
        parts = [p_ for p_ in parts if p_.strip()]
        try:
            lo, hi = (float(p_) for p_ in parts)
        except ValueError:
            raise CalibrationError(f"bad range {item!r}: expected LO-HI in rad/s, e.g. 0.6-1.9") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise CalibrationError(f"bad range {item!r}: need 0 <= LO < HI, finite")
        out.append((lo, hi))
    if not out:
        raise CalibrationError(f"no range in {text!r}: expected e.g. '0.6-1.9,2.7-8.1'")
    return out


def select_range(omega: Any, lo: float, hi: float, rtol: float = 1e-9) -> np.ndarray:
    """Boolean mask of the points with lo <= ω <= hi (inclusive, relative slack ``rtol``)."""
    w = np.asarray(omega, dtype=float)
    return (w >= lo * (1 - rtol)) & (w <= hi * (1 + rtol))


def fit_ranges(omega: Any, Gp: Any, Gpp: Any, law: str, ranges: Sequence[tuple[float, float]],
               **kwargs: Any) -> list[FitResult]:
    """Fit the registered law ``law`` separately on each (lo, hi) range [rad/s]."""
    w, gp, gpp = _check_data(omega, Gp, Gpp)
    out = []
    for lo, hi in ranges:
        sel = select_range(w, lo, hi)
        if not np.any(sel):
            raise CalibrationError(f"no data point in the range {lo:g}-{hi:g} rad/s")
        try:
            out.append(_fit(law, w[sel], gp[sel], gpp[sel], **kwargs))
        except CalibrationError as exc:
            raise CalibrationError(f"range {lo:g}-{hi:g} rad/s: {exc}") from None
    return out


#: Keyword options each fitter takes. The laws with a specialised fitter (variable projection
#: on Maxwell arms) are looked up by class; every other registered law gets :func:`fit_law`.
_GENERIC_OPTIONS = ("n_starts", "seed")
_SPECIALISED = {
    MaxwellLaw: (fit_maxwell, ("arms", "fit_k_e", "max_arms", "auto_rtol", "auto_atol_pct",
                               "n_starts", "seed")),
    BurgersLaw: (fit_burgers, ("n_grid", "n_refine", "seed")),
}


def _fitter(law: str):
    """(fit(omega, G', G'', **options), option names) of the registered law ``law``."""
    try:
        cls = law_class(law)
    except ValueError as exc:
        raise CalibrationError(str(exc)) from None
    if cls in _SPECIALISED:
        return _SPECIALISED[cls]
    return (lambda w, gp, gpp, **kw: fit_law(law, w, gp, gpp, **kw)), _GENERIC_OPTIONS


def _fit(law: str, w, gp, gpp, **kwargs) -> FitResult:
    fit, options = _fitter(law)
    return fit(w, gp, gpp, **{k: v for k, v in kwargs.items() if k in options})


def scale_params(law: str, params: dict, beta: float) -> dict:
    """Macro -> micro: every stiffness and viscosity divided by β (G*_sample = β G*_law)."""
    if not (isinstance(beta, (int, float)) and math.isfinite(beta) and beta > 0):
        raise CalibrationError(f"beta must be a finite number > 0, got {beta!r}")
    p = check_params(law, params)
    out = {}
    for key, v in p.items():
        out[key] = [x / beta for x in v] if isinstance(v, list) else v / beta
    return check_params(law, out)


# --------------------------------------------------------------------------- CLI


class _UsageError(Exception):
    pass


class _HelpExit(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # no SystemExit from inside main()
        raise _UsageError(message)

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise _HelpExit(status)


def _arms_arg(s: str):
    if s == "auto":
        return s
    try:
        n = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'auto', got {s!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer or 'auto', got {s!r}")
    return n


def _positive_float(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {s!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {s!r}")
    return v


def _positive_int(s: str) -> int:
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {s!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {s!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="tibpm calibrate",
                description="Fit a bond law (any registered law: generalized Maxwell and "
                            "Burgers by variable projection, the others by a least-squares fit "
                            "of their closed-form G*) to oscillatory rheometer data (G', G'' "
                            "against omega) and write the bond-law parameters.")
    p.add_argument("data", metavar="DATA",
                   help="CSV/whitespace table, RepTate .tts/.osc, or a tibpm rheometer record .nc")
    p.add_argument("--law", required=True, choices=law_names())
    p.add_argument("--arms", type=_arms_arg, default=None,
                   help="maxwell: number of arms, or 'auto' (default auto)")
    p.add_argument("--max-arms", type=_positive_int, default=MAX_ARMS,
                   help=f"largest arm count tried by --arms auto (default {MAX_ARMS})")
    p.add_argument("--auto-rtol", type=float, default=0.1,
                   help="--arms auto: N is enough when RMSD(N) - RMSD(N+1) <= "
                        "max(auto-atol, auto-rtol * RMSD(N+1)) (default 0.1)")
    p.add_argument("--auto-atol", type=float, default=0.02,
                   help="--arms auto: absolute tolerance in RMSD percentage points (default 0.02)")
    p.add_argument("--no-k-e", action="store_true", help="maxwell: no parallel spring (k_e = 0)")
    p.add_argument("--omega-min", type=_positive_float, metavar="W",
                   help="use only data with omega >= W [rad/s]")
    p.add_argument("--omega-max", type=_positive_float, metavar="W",
                   help="use only data with omega <= W [rad/s]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--split", type=_positive_int, metavar="K",
                   help="also fit K sub-ranges of consecutive points (nearly equal counts)")
    g.add_argument("--ranges", metavar="LIST",
                   help="also fit these sub-ranges [rad/s], e.g. '0.6-1.9,2.7-8.1'")
    b = p.add_mutually_exclusive_group()
    b.add_argument("--factor", choices=("bulk", "slab", "none"),
                   help="micro-macro factor beta of the bond law = fitted law / beta "
                        "(default bulk: the shear factor of --factor-scene's packing made "
                        "fully periodic, which transfers to any geometry; slab: that "
                        "packing's rheometer slab beta, plates' boundary layer included; "
                        "none: beta = 1)")
    b.add_argument("--beta", type=_positive_float, metavar="B",
                   help="micro-macro factor: the written bond law is the fitted law / B")
    b.add_argument("--beta-from", metavar="RECORD.nc",
                   help="read beta as micro_macro_factor (the slab beta) from a tibpm "
                        "rheometer record")
    p.add_argument("--factor-scene", default="oscillatory_shear", metavar="SCENE",
                   help="scene whose packing and bonds set --factor (default "
                        "oscillatory_shear, the packaged rheometer: cubic, alpha = 1)")
    p.add_argument("--out", metavar="PARAMS.toml",
                   help="write the bond-law parameter file (with sub-ranges also "
                        "STEM_range<i>.toml per range)")
    p.add_argument("--plot", metavar="PNG", help="plot data and fit (log-log)")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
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
    return p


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
    for f in res.flags:
        lines.append(f"  note: {f}")
    return lines


_RG1, _RG2 = "RMSD G'", "RMSD G''"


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


def _plot(path: str, full: FitResult, subs: list[tuple[str, FitResult]], title: str) -> None:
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


def _range_path(out: str, i: int) -> str:
    stem, ext = os.path.splitext(out)
    return f"{stem}_range{i}{ext or '.toml'}"


def _scene_factor(kind: str, scene_name: str) -> tuple[float, str]:
    """The micro-macro factor ``kind`` of a scene's packing (tibpm.scenes.build)."""
    from tibpm.scenes.build import calibration_factor
    from tibpm.scenes.loader import SceneError, load_scene

    try:
        return calibration_factor(kind, load_scene(scene_name))
    except SceneError as exc:
        raise CalibrationError(f"--factor-scene {scene_name}: {exc}") from None


def _write(path: str, res: FitResult, beta: float, source: str, argv: Sequence[str],
           label: str | None = None, beta_kind: str = "given") -> None:
    from tibpm.io.paramfile import write_params

    bond = scale_params(res.law, res.params, beta)
    meta = {
        "source": os.path.abspath(source),
        "beta": beta,
        "beta_kind": beta_kind,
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
    if label:
        meta["range"] = label
    cmd = "tibpm calibrate " + " ".join(argv)
    write_params(path, res.law, bond, meta, comment=f"written by {cmd}")


def _run(args, argv: Sequence[str]) -> int:
    from tibpm.analysis.rheodata import read_micro_macro_factor, read_rheo

    if "arms" not in _fitter(args.law)[1] and (args.arms is not None or args.no_k_e):
        raise CalibrationError(f"--arms and --no-k-e apply to a fit by Maxwell arms "
                               f"(--law maxwell), not to --law {args.law}")
    data = read_rheo(args.data, omega_unit=args.omega_unit, modulus_unit=args.modulus_unit,
                     drop_bad=args.drop_bad)
    from tibpm.analysis.data_doubts import data_doubts, fit_doubt

    for text in data_doubts(data):
        warnings.warn(text, UserWarning, stacklevel=2)
    w, gp, gpp = data.omega, data.storage, data.loss
    sel = np.ones(w.size, bool)
    if args.omega_min is not None:
        sel &= w >= args.omega_min
    if args.omega_max is not None:
        sel &= w <= args.omega_max
    if not np.any(sel):
        raise CalibrationError(f"{args.data}: no data point within the omega limits")
    w, gp, gpp = w[sel], gp[sel], gpp[sel]
    if args.beta is not None:
        beta, beta_kind = args.beta, "given (--beta)"
    elif args.beta_from is not None:
        beta = read_micro_macro_factor(args.beta_from)
        beta_kind = f"slab beta of record {args.beta_from} (--beta-from)"
    else:
        beta, beta_kind = _scene_factor(args.factor or "bulk", args.factor_scene)
    kwargs: dict[str, Any] = {  # each fitter takes those it knows (_fit)
        "arms": "auto" if args.arms is None else args.arms, "fit_k_e": not args.no_k_e,
        "max_arms": args.max_arms, "auto_rtol": args.auto_rtol,
        "auto_atol_pct": args.auto_atol, "n_starts": max(args.starts, 0), "seed": args.seed}
    try:
        full = _fit(args.law, w, gp, gpp, **kwargs)
    except CalibrationError as exc:
        raise CalibrationError(f"{args.data}: {exc}") from None
    doubt = fit_doubt(full, "full-range fit")
    if doubt:
        warnings.warn(doubt, UserWarning, stacklevel=2)
    ranges = None
    if args.split is not None:
        ranges = split_ranges(w, args.split)
    elif args.ranges is not None:
        ranges = parse_ranges(args.ranges)
    subs: list[tuple[str, FitResult]] = []
    if ranges:
        try:
            res = fit_ranges(w, gp, gpp, args.law, ranges, **kwargs)
        except CalibrationError as exc:
            raise CalibrationError(f"{args.data}: {exc}") from None
        subs = [(f"{r.omega_range[0]:.4g}-{r.omega_range[1]:.4g}", r) for r in res]
    written = []
    if args.out:
        _write(args.out, full, beta, args.data, argv, beta_kind=beta_kind)
        written.append(args.out)
        for i, (label, r) in enumerate(subs, 1):
            pth = _range_path(args.out, i)
            _write(pth, r, beta, args.data, argv, label=label, beta_kind=beta_kind)
            written.append(pth)
    if args.plot:
        _plot(args.plot, full, subs, f"{os.path.basename(args.data)}: {args.law}, "
                                     f"RMSD {full.rmsd_pct:.3g} %")
    if args.json:
        d = full.to_dict()
        d["source"] = args.data
        d["beta"] = beta
        d["beta_kind"] = beta_kind
        d["bond_params"] = scale_params(full.law, full.params, beta)
        if subs:
            d["ranges"] = []
            for label, r in subs:
                rd = r.to_dict()
                rd["bond_params"] = scale_params(r.law, r.params, beta)
                d["ranges"].append(rd)
        d["written"] = written
        print(json.dumps(_json_safe(d), indent=1))
        return 0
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
    print("\n".join(lines))
    return 0


def parse_args(parser: _Parser, argv: Sequence[str]):
    """(args, None), or (None, exit status) after a usage error (2) or --help (0)."""
    try:
        return parser.parse_args(argv), None
    except _UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return None, 2
    except _HelpExit as exc:
        return None, int(exc.args[0] or 0) if exc.args else 0


def main(argv: list[str] | None = None) -> int:
    """``tibpm calibrate`` entry point; returns the exit status (0 ok, 2 bad data or options,
    1 a file that could not be written, 130 interrupted)."""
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


if __name__ == "__main__":  # python -m tibpm.analysis.calibrate
    sys.exit(main())
