"""The options and rules every calibration command shares (``tibpm calibrate``,
``tibpm calibrate-time``): the micro–macro factor (one convention: the written bond law =
fitted material law / β, β the bulk factor unless told otherwise), the intervals
(``--bootstrap``) and their ``[meta]`` entries, the check of an output path before the fit."""

from __future__ import annotations

import argparse
import os
from typing import Any

from tibpm.analysis.fit_common import CalibrationError
from tibpm.cli.arguments import positive_float, positive_int

__all__ = ["CONVENTION", "add_factor_options", "add_interval_options", "interval_meta_entries",
           "check_output_path", "factor_of"]

#: the factor rule every calibration command follows, written to the parameter file's [meta]
CONVENTION = ("bond law = fitted material shear law / beta (every stiffness and viscosity); "
              "beta from --factor (default bulk), --beta or --beta-from")


def add_factor_options(p: argparse.ArgumentParser) -> None:
    """Add the micro-macro factor options (``--factor``, ``--beta``, ``--beta-from``,
    ``--factor-scene``) that every calibration command shares: one convention, the written
    bond law = fitted material law / β, β the bulk factor unless told otherwise."""
    b = p.add_mutually_exclusive_group()
    b.add_argument("--factor", choices=("bulk", "slab", "none"),
                   help="micro-macro factor beta of the bond law = fitted law / beta "
                        "(default bulk: the shear factor of --factor-scene's packing made "
                        "fully periodic, which transfers to any geometry; slab: that "
                        "packing's rheometer slab beta, plates' boundary layer included; "
                        "none: beta = 1)")
    b.add_argument("--beta", type=positive_float, metavar="B",
                   help="micro-macro factor: the written bond law is the fitted law / B")
    b.add_argument("--beta-from", metavar="RECORD.nc",
                   help="read beta as micro_macro_factor (the slab beta) from a tibpm "
                        "rheometer record")
    p.add_argument("--factor-scene", default="oscillatory_shear", metavar="SCENE",
                   help="scene whose packing and bonds set --factor (default "
                        "oscillatory_shear, the packaged rheometer: cubic, alpha = 1)")


def add_interval_options(p: argparse.ArgumentParser) -> None:
    """Add ``--bootstrap [N]``: the intervals also from N refits to data rows resampled with
    replacement (:func:`tibpm.analysis.uncertainty.bootstrap_fits`), beside the covariance
    ones every fit reports."""
    from tibpm.analysis.uncertainty import BOOTSTRAP_DEFAULT, BOOTSTRAP_KINDS

    p.add_argument("--bootstrap", nargs="?", type=positive_int, const=BOOTSTRAP_DEFAULT,
                   default=0, metavar="N",
                   help="also 95 %% intervals from N bootstrap refits over the data points "
                        f"(default N {BOOTSTRAP_DEFAULT}; off without the option)")
    p.add_argument("--bootstrap-kind", choices=BOOTSTRAP_KINDS, default=BOOTSTRAP_KINDS[0],
                   help="residuals: the fit's residuals resampled onto the fitted curve at "
                        "the data's own points (default); pairs: the data points resampled")


def interval_meta_entries(u: dict | None) -> dict[str, Any]:
    """The parameter file's ``[meta]`` entries of an ``uncertainty`` dict (material law, before
    β): level and method, the intervals of η₀, μ′(10 rad/s) and of every free parameter, the
    log covariance (``covariance``, which a scene run carries to its prediction's band), and
    with a bootstrap the same intervals by it."""
    if not u:
        return {}
    out = {"interval_level": u["level"], "interval_method": u["method"]}
    for key in ("zero_shear_viscosity", "mu_10"):
        out[f"{key}_interval_material"] = [u[key]["low"], u[key]["high"]]
    out["parameter_intervals_material"] = {k: [v["low"], v["high"]]
                                           for k, v in u["parameters"].items()}
    if "covariance" in u:
        out["covariance"] = u["covariance"]
    b = u.get("bootstrap")
    if b:
        out["bootstrap_method"] = b["method"]
        for key in ("zero_shear_viscosity", "mu_10"):
            out[f"{key}_interval_bootstrap_material"] = [b[key]["low"], b[key]["high"]]
        out["parameter_intervals_bootstrap_material"] = {k: [v["low"], v["high"]]
                                                         for k, v in b["parameters"].items()}
    return out


def _scene_factor(kind: str, scene_name: str) -> tuple[float, str]:
    """The micro-macro factor ``kind`` of a scene's packing (tibpm.scenes.build)."""
    from tibpm.scenes.build import calibration_factor
    from tibpm.scenes.loader import SceneError, load_scene

    try:
        return calibration_factor(kind, load_scene(scene_name))
    except SceneError as exc:
        raise CalibrationError(f"--factor-scene {scene_name}: {exc}") from None


def check_output_path(option: str, path: str | None) -> None:
    """Refuse (CalibrationError, exit 2) an output ``path`` of ``option`` that cannot be
    written: a folder, or a file in a folder that does not exist or is not writable. Called
    before the fit."""
    if path is None:
        return
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise CalibrationError(f"{option} {path}: is a folder, expected a file name")
    if not os.path.isdir(folder):
        raise CalibrationError(f"{option} {path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise CalibrationError(f"{option} {path}: folder {folder} is not writable")


def factor_of(args) -> tuple[float, str]:
    """(β, what it is) from --beta, --beta-from or --factor (default bulk) of
    :func:`add_factor_options`."""
    from tibpm.analysis.rheodata import read_micro_macro_factor

    if args.beta is not None:
        return args.beta, "given (--beta)"
    if args.beta_from is not None:
        return (read_micro_macro_factor(args.beta_from),
                f"slab beta of record {args.beta_from} (--beta-from)")
    return _scene_factor(args.factor or "bulk", args.factor_scene)
