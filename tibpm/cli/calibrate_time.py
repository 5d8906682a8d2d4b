"""``tibpm calibrate-time``: fit a generalized Maxwell law to time-domain data (no Taichi).

Relaxation G(t)/E(t), creep J(t)/D(t), or the force curve of a compression-then-hold test
(:mod:`tibpm.analysis.time_domain`); writes the bond-law parameter file by the rule
``tibpm calibrate`` follows for oscillatory data: the shear law / β, β the bulk factor by
default (``--factor``, ``--beta``, ``--beta-from``). Exit codes as
every tibpm command: 0 done, 1 a file that could not be written, 2 bad data or options,
130 interrupted.
"""

from __future__ import annotations

import json
import math
import os
import sys
from typing import Sequence

from tibpm.analysis.data_doubts import RMSD_DOUBT_PCT
from tibpm.analysis.fit_common import CalibrationError, _json_safe
from tibpm.cli.arguments import Parser, arms_count, parse_args, positive_float
from tibpm.cli.calibrate_options import (CONVENTION, add_factor_options, add_interval_options,
                                         check_output_path, factor_of, interval_meta_entries)
from tibpm.laws.scaling import scale_params


def build_parser() -> Parser:
    """The parser of ``tibpm calibrate-time DATA [options]``."""
    p = Parser(prog="tibpm calibrate-time",
                description="Fit a generalized Maxwell law to a stress-relaxation, creep or "
                            "compression-then-hold force curve and write the bond-law "
                            "parameters: the shear law / beta (default: the bulk factor, as "
                            "tibpm calibrate).")
    p.add_argument("data", metavar="DATA",
                   help="table with time [s] and relaxation_modulus / G(t) / E(t) [Pa], "
                        "creep_compliance / J(t) [1/Pa], or force [N] (and distance [m])")
    p.add_argument("--arms", type=arms_count, default="auto",
                   help="number of Maxwell arms, or 'auto' (default)")
    p.add_argument("--no-k-e", action="store_true", help="no parallel spring (k_e = 0)")
    p.add_argument("--poisson", type=float, default=0.5, metavar="NU",
                   help="Poisson ratio for tensile data: G = E/(2(1+NU)) (default 0.5)")
    g = p.add_argument_group("force curves")
    g.add_argument("--height", type=positive_float, metavar="M", help="sample height [m]")
    a = g.add_mutually_exclusive_group()
    a.add_argument("--area", type=positive_float, metavar="M2", help="contact area [m²]")
    a.add_argument("--diameter", type=positive_float, metavar="M",
                   help="diameter of a cylindrical sample [m]")
    g.add_argument("--plate-speed", type=positive_float, metavar="M_PER_S",
                   help="plate speed of the compression [m/s] (without a distance column)")
    g.add_argument("--ramp-time", type=positive_float, metavar="S",
                   help="duration of the compression before the hold [s]")
    add_factor_options(p)
    add_interval_options(p)
    p.add_argument("--out", metavar="PARAMS.toml", help="write the bond-law parameter file")
    p.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    return p


def _warn(text: str) -> None:
    print(f"tibpm calibrate-time: warning: {text}", file=sys.stderr)


def _fit(args):
    from tibpm.analysis.data_doubts import time_doubts
    from tibpm.analysis.time_domain import fit_time_data, read_time_data

    data = read_time_data(args.data)
    for text in time_doubts(data):
        _warn(text)
    kwargs = {"arms": args.arms, "poisson_ratio": args.poisson}
    if data.kind != "creep":
        kwargs["fit_k_e"] = not args.no_k_e
    if data.kind == "force":
        area = args.area or (math.pi * args.diameter ** 2 / 4 if args.diameter else None)
        if args.height is None or area is None:
            raise CalibrationError(f"{args.data}: a force curve needs --height and --area "
                                   "(or --diameter)")
        kwargs.update(height=args.height, area=area)
        if data.displacement is None:
            if args.plate_speed is None or args.ramp_time is None:
                raise CalibrationError(f"{args.data}: no distance column: give --plate-speed "
                                       "and --ramp-time")
            kwargs.update(plate_speed=args.plate_speed, ramp_time=args.ramp_time)
    try:
        return data, fit_time_data(data, **kwargs), kwargs
    except CalibrationError as exc:
        raise CalibrationError(f"{args.data}: {exc}") from None


def intervals(args, data, fit, kwargs) -> dict | None:
    """The 95 % intervals of the shear law's parameters, η₀, μ′(10 rad/s) and G(t) at the data's
    times, from the linearised covariance of the time-domain fit's residuals
    (:func:`tibpm.analysis.time_domain.time_residuals`) and, with ``--bootstrap N``, from N
    refits to resampled data rows; None where the data leave no degree of freedom."""
    import numpy as np

    from tibpm.analysis.time_domain import time_residuals
    from tibpm.analysis.uncertainty import (bootstrap_fits, covariance_from_residuals,
                                            interval_meta)
    from tibpm.analysis.viscoelastic import (dynamic_viscosity, relaxation_modulus,
                                             zero_shear_viscosity)

    resid, rows = time_residuals(data, **{**kwargs, "poisson_ratio": fit.poisson_ratio})
    cov = covariance_from_residuals("maxwell", fit.shear_params, resid)
    if cov.dof <= 0:
        return None
    times = np.asarray(data.time, float)

    def bands(est):
        out = {}
        for key, f in (("zero_shear_viscosity", lambda p: zero_shear_viscosity("maxwell", p)),
                       ("mu_10", lambda p: dynamic_viscosity("maxwell", p, 10.0)),
                       ("relaxation_modulus", lambda p: relaxation_modulus("maxwell", p, times))):
            v, lo, hi = est.interval(f)
            out[key] = {"value": v.tolist(), "low": lo.tolist(), "high": hi.tolist()}
        out["parameters"] = {k: {"value": v, "low": lo, "high": hi} for k, (v, lo, hi)
                             in est.parameter_intervals().items()}
        out["level"], out["method"] = est.level, est.method
        return out

    u = bands(cov)
    u["time"] = times.tolist()
    u["covariance"] = interval_meta(cov)
    if args.bootstrap:
        u["bootstrap"] = bands(bootstrap_fits("maxwell", fit.shear_params, resid, rows,
                                              args.bootstrap, seed=0,
                                              kind=args.bootstrap_kind,
                                              relative=data.kind != "force"))
    return u


def _report(args, data, fit, beta, beta_kind) -> list[str]:
    p = fit.shear_params
    lines = [f"tibpm calibrate-time: {args.data}: {data.kind} ({data.modulus}), "
             f"{data.time.size} points, {len(p['k'])} arm(s), RMSD {fit.rmsd_pct:.3g} %",
             f"  {'arm':>3}  {'k [Pa]':>12}  {'mu [Pa s]':>12}  {'tau [s]':>10}   (shear law)"]
    for i, (k, mu) in enumerate(zip(p["k"], p["mu"]), 1):
        lines.append(f"  {i:>3}  {k:12.5g}  {mu:12.5g}  {mu / k:10.4g}")
    lines.append(f"  k_e = {p['k_e']:.5g} Pa;  sum mu = {fit.viscosity_sum:.5g} Pa s;  "
                 f"mu'(10 rad/s) = {float(fit.dynamic_viscosity(10.0)):.5g} Pa s")
    if data.modulus == "E":
        lines.append(f"  tensile data: shear law = E law / {2 * (1 + fit.poisson_ratio):g} "
                     f"(Poisson ratio {fit.poisson_ratio:g})")
    u = getattr(args, "_intervals", None)
    for key, label in (("", "Jacobian covariance"), ("bootstrap", "bootstrap")):
        est = (u.get(key) if key else u) if u else None
        if est:
            e, m = est["zero_shear_viscosity"], est["mu_10"]
            lines.append(f"  {100 * est['level']:g} % intervals ({label}): eta0 "
                         f"{e['low']:.5g}-{e['high']:.5g} Pa s;  mu'(10) "
                         f"{m['low']:.5g}-{m['high']:.5g} Pa s")
    lines.append(f"bond law = shear law / beta, beta = {beta:g} ({beta_kind})")
    return lines


def _run(args, argv: Sequence[str]) -> int:
    from tibpm.io.paramfile import write_params

    if not (-1.0 < args.poisson <= 0.5):
        raise CalibrationError(f"--poisson {args.poisson}: expected -1 < NU ≤ 0.5")
    check_output_path("--out", args.out)
    data, fit, kwargs = _fit(args)
    args._intervals = intervals(args, data, fit, kwargs)
    beta, beta_kind = factor_of(args)
    bond = scale_params("maxwell", fit.shear_params, beta)
    lines = _report(args, data, fit, beta, beta_kind)
    if fit.rmsd_pct > RMSD_DOUBT_PCT:
        _warn(f"{args.data}: RMSD {fit.rmsd_pct:.3g} % is above {RMSD_DOUBT_PCT:g} %: the "
              "generalized Maxwell law does not describe these data")
    if args.out:
        meta = {"source": os.path.abspath(args.data), "kind": data.kind,
                "modulus": data.modulus, "poisson_ratio": fit.poisson_ratio, "beta": beta,
                "beta_kind": beta_kind, "convention": CONVENTION,
                "rmsd_pct": fit.rmsd_pct, "material_params": fit.shear_params,
                **interval_meta_entries(args._intervals)}
        write_params(args.out, "maxwell", bond, meta,
                     comment="written by tibpm calibrate-time " + " ".join(argv))
        lines.append(f"wrote {args.out}")
    if args.json:
        print(json.dumps(_json_safe({"source": args.data, "kind": data.kind,
                                     "modulus": data.modulus, "params": fit.params,
                                     "shear_params": fit.shear_params, "bond_params": bond,
                                     "beta": beta, "beta_kind": beta_kind,
                                     "rmsd_pct": fit.rmsd_pct, "auto": fit.auto,
                                     "uncertainty": args._intervals,
                                     "written": [args.out] if args.out else []}), indent=1))
    else:
        print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 1 not written, 2 bad input, 130 Ctrl-C)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args, status = parse_args(build_parser(), argv)
    if args is None:
        return status
    try:
        return _run(args, argv)
    except KeyboardInterrupt:
        print("tibpm calibrate-time: error: interrupted (Ctrl-C)", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:
        print(f"tibpm calibrate-time: error: {exc}", file=sys.stderr)
        return 2 if isinstance(exc, ValueError) else 1
