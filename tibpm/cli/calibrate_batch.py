"""``tibpm calibrate FILES... --law ... [--scheduler ADDRESS [--tls-ca-file, --tls-cert,
--tls-key]]``: one fit per data file, as dask tasks (:mod:`tibpm.study.batch_calibrate`).

Every file is fitted on a worker by the single-file ``tibpm calibrate`` with the same fit
options; the parameter files, summaries and table go to ``--out-dir`` (STEM.toml, STEM.json,
calibration_table.csv). Exit codes: 0 every file fitted, 1 some failed (the others are kept),
2 bad input.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import sys
import tempfile
from pathlib import Path

from tibpm.cli.arguments import Parser, UsageError
from tibpm.cli.calibrate import PROG, add_fit_options, build_parser
from tibpm.cli.calibrate import main as calibrate_main
from tibpm.cli.sweep import add_tls_options, tls_files
from tibpm.study import batch_calibrate
from tibpm.study.cluster import WORKER_LOCK, StudyError, connect, describe_client

BATCH_OPTIONS = ("--scheduler", "--workers", "--out-dir", "--retries", "--timeout",
                 "--tls-ca-file", "--tls-cert", "--tls-key")
BATCH_FLAGS = ("--quiet",)
NOT_IN_BATCH = ("--out", "--plot", "--json")


def batch_parser() -> Parser:
    """The parser of ``tibpm calibrate FILES... [fit options] [batch options]``."""
    p = Parser(prog=f"{PROG} FILES...", add_help=False)
    p.add_argument("files", nargs="*")
    add_fit_options(p)
    p.add_argument("--scheduler", metavar="ADDRESS")
    add_tls_options(p)
    p.add_argument("--workers", type=int, metavar="N")
    p.add_argument("--out-dir", default="calibrated", metavar="DIR")
    p.add_argument("--retries", type=int, default=2, metavar="N")
    p.add_argument("--timeout", type=float, metavar="S")
    p.add_argument("--quiet", action="store_true")
    return p


def _fit_options() -> set[str]:
    """The single-file calibration's options that take a value."""
    return {s for a in build_parser()._actions for s in a.option_strings if a.nargs != 0}


def split_argv(argv) -> tuple[list, list, list]:
    """(data files, fit options for every file, the batch option tokens)."""
    takes_value = _fit_options()
    files, fit, own = [], [], []
    i = 0
    while i < len(argv):
        tok = argv[i]
        name = tok.split("=", 1)[0]
        inline = "=" in tok and tok.startswith("--")
        if name in BATCH_OPTIONS or name in BATCH_FLAGS:
            n = 1 if inline or name in BATCH_FLAGS else 2
            own += argv[i:i + n]
        elif name in takes_value:
            n = 1 if inline else 2
            fit += argv[i:i + n]
        elif tok.startswith("-") and tok != "-":
            n = 1
            fit.append(tok)
        else:
            n = 1
            files.append(tok)
        i += n
    return files, fit, own


def is_batch(argv) -> bool:
    """True when ``tibpm calibrate ARGV`` is a batch: several files or a batch option."""
    files, fit, own = split_argv(argv)
    if any(t.split("=", 1)[0] == "--shift" for t in fit):   # several files, one master curve
        return False
    return len(files) > 1 or bool(own)


# ----------------------------------------------------------------------------- worker side
def fit_file(name: str, data: bytes, fit_args: list) -> dict:
    """Fit one data file (its bytes; ``name`` keeps the suffix that selects the reader) with
    ``tibpm calibrate NAME FIT_ARGS --out P.toml --json``; return the summary, the parameter
    file's text and the temporary paths used. Runs on a dask worker."""
    with WORKER_LOCK, tempfile.TemporaryDirectory(prefix="tibpm-fit-") as tmp:
        src = Path(tmp) / Path(name).name
        src.write_bytes(data)
        params = Path(tmp) / "params.toml"
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = calibrate_main([str(src), *fit_args, "--out", str(params), "--json"])
        if rc != 0:
            raise StudyError(err.getvalue().strip().replace(str(src), name)
                             or f"tibpm calibrate exited with {rc}")
        warnings = [line.replace(str(src), name) for line in err.getvalue().splitlines()
                    if line.startswith(f"{PROG}: warning:")]
        return {"summary": dict(json.loads(out.getvalue()), warnings=warnings),
                "params_text": params.read_text(), "temp_source": os.path.abspath(src),
                "temp_params": str(params)}


#: :func:`tibpm.study.batch_calibrate.run_batch` with every file fitted by :func:`fit_file`.
run_batch = functools.partial(batch_calibrate.run_batch, fit_file=fit_file)


# ----------------------------------------------------------------------------- client side
def main(argv) -> int:
    """``tibpm calibrate FILES... [--scheduler A] [--workers N] [--out-dir DIR]``: 0 when every
    file is fitted, 1 when some failed (the others are kept), 2 on bad input."""
    from tibpm.analysis.rheodata import read_micro_macro_factor

    try:
        args = batch_parser().parse_intermixed_args(argv)
    except UsageError as exc:
        return _usage(str(exc))
    files, fit_args, _ = split_argv(argv)
    bad = [t for t in fit_args if t.split("=", 1)[0] in NOT_IN_BATCH]
    if bad:
        return _usage(f"{bad[0]}: not with several files; parameter files go to --out-dir "
                      f"{args.out_dir} (STEM.toml, STEM.json, {batch_calibrate.TABLE})")
    if not files:
        return _usage("no data file given")
    if args.law is None:
        return _usage("--law is required (a batch fits oscillatory data)")
    from tibpm.analysis.fit_common import CalibrationError
    from tibpm.cli.calibrate import refuse_time_domain
    for path in files:
        try:
            refuse_time_domain(path)
        except CalibrationError as exc:
            return _usage(f"{exc}; a batch fits oscillatory data only")
    if os.path.exists(args.out_dir) and not os.path.isdir(args.out_dir):
        return _usage(f"--out-dir {args.out_dir}: is a file, expected a folder")
    if "--beta-from" in fit_args:   # the record is on this machine: send its β instead
        i = fit_args.index("--beta-from")
        fit_args[i:i + 2] = ["--beta", repr(read_micro_macro_factor(fit_args[i + 1]))]
    stream = sys.stderr
    try:
        with connect(args.scheduler, args.workers, **tls_files(args)) as client:
            if not args.quiet:
                print(describe_client(client), file=stream, flush=True)
            outcome, rows, table = run_batch(client, files, fit_args, args.out_dir,
                                             args.retries, args.timeout, not args.quiet, stream)
    except StudyError as exc:
        print(f"tibpm calibrate: error: {exc}", file=sys.stderr)
        return 2
    for key in outcome.ran:   # the workers' warnings (one frequency, a large RMSD, ...)
        for line in batch_calibrate.saved_summary(args.out_dir, key).get("warnings", []):
            print(line, file=sys.stderr)
    if outcome.skipped:
        print(skipped_line(outcome.skipped, files, args.out_dir), file=sys.stderr)
    if not outcome.complete:
        for key, err in outcome.failed.items():
            print(f"  failed: {key}: {err}", file=sys.stderr)
        print(f"tibpm calibrate: error: {len(outcome.failed)} of {len(files)} file(s) failed; "
              "the others are in " + str(Path(args.out_dir).resolve()), file=sys.stderr)
        return 1
    _print_table(rows, table)
    return 0


def skipped_line(skipped, files, out_dir) -> str:
    """The note of a repeated batch: which files it did not fit again (their STEM.toml and
    STEM.json in ``out_dir`` came from the same file and fit options) and how to refit one."""
    names = [f for f in files if Path(f).stem in set(skipped)]
    return (f"tibpm calibrate: {len(names)} of {len(files)} file(s) not fitted again, their "
            f"parameter files in {Path(out_dir).resolve()} are from the same data and options: "
            + ", ".join(names) + " (delete STEM.json there to fit one again)")


def _print_table(rows, table) -> None:
    print(f"{'file':30s} {'law':8s} {'arms':>4s} {'RMSD G′ %':>10s} {'RMSD G″ %':>10s} "
          f"{'η0 [Pa·s]':>12s}")
    for r in rows:
        print(f"{r['file'][-30:]:30s} {r['law']:8s} {str(r['arms']):>4s} "
              f"{r['rmsd_storage_pct']:10.4g} {r['rmsd_loss_pct']:10.4g} "
              f"{r['zero_shear_viscosity']:12.6g}")
    print(f"table written: {table}")


def _usage(msg: str) -> int:
    print(f"tibpm calibrate: error: {msg}", file=sys.stderr)
    return 2
