"""``tibpm calibrate FILES... --law ... [--scheduler ADDRESS]``: one fit per data file, as tasks.

Every data file is fitted on a worker by the single-file calibration (``tibpm.analysis
.calibrate.main`` with the same fit options), which writes ``DIR/STEM.toml`` (the parameter
file) and returns its JSON summary; the client writes ``DIR/STEM.json`` (the summary, the
source and the fit options) and, once every file is done, ``DIR/calibration_table.csv`` with
one row per file. The data file's bytes travel with the task, so the workers need not see the
client's disk. A batch run again skips the files whose parameter file and summary exist for
the same source and options.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import os
import sys
import tempfile
from pathlib import Path

from tibpm.study.cluster import WORKER_LOCK, StudyError, Task, connect, describe_client, run_tasks, \
    write_bytes

BATCH_OPTIONS = ("--scheduler", "--workers", "--out-dir", "--retries", "--timeout")
BATCH_FLAGS = ("--quiet",)
NOT_IN_BATCH = ("--out", "--plot", "--json")
TABLE = "calibration_table.csv"
COLUMNS = ("file", "law", "arms", "n_points", "omega_min", "omega_max", "rmsd_storage_pct",
           "rmsd_loss_pct", "rmsd_pct", "zero_shear_viscosity", "beta", "bond_params")


def _fit_options() -> set[str]:
    """The single-file calibration's options that take a value."""
    from tibpm.analysis.calibrate import build_parser

    return {s for a in build_parser()._actions for s in a.option_strings if a.nargs != 0}


def split_argv(argv) -> tuple[list, list, list]:
    """(data files, fit options for every file, this module's own option tokens)."""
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
    """True when ``tibpm calibrate ARGV`` is a batch: several files or a cluster option."""
    files, _, own = split_argv(argv)
    return len(files) > 1 or bool(own)


def _own_parser():
    p = argparse.ArgumentParser(prog="tibpm calibrate FILES...", add_help=False)
    p.add_argument("files", nargs="*")
    p.add_argument("--scheduler", metavar="ADDRESS")
    p.add_argument("--workers", type=int, metavar="N")
    p.add_argument("--out-dir", default="calibrated", metavar="DIR")
    p.add_argument("--retries", type=int, default=2, metavar="N")
    p.add_argument("--timeout", type=float, metavar="S")
    p.add_argument("--quiet", action="store_true")
    return p


# ----------------------------------------------------------------------------- worker side
def fit_file(name: str, data: bytes, fit_args: list) -> dict:
    """Fit one data file (its bytes; ``name`` keeps the suffix that selects the reader) with
    ``tibpm calibrate NAME FIT_ARGS --out P.toml --json``; return the summary, the parameter
    file's text and the temporary paths used. Runs on a dask worker."""
    from tibpm.analysis.calibrate import main as calibrate_main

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
        return {"summary": json.loads(out.getvalue()), "params_text": params.read_text(),
                "temp_source": os.path.abspath(src), "temp_params": str(params)}


# ----------------------------------------------------------------------------- client side
def _stem_paths(files, out_dir: Path) -> dict:
    seen: dict[str, str] = {}
    for f in files:
        stem = Path(f).stem
        if stem in seen:
            raise StudyError(f"{f} and {seen[stem]}: two data files with the name {stem!r} "
                             f"would write the same {out_dir / (stem + '.toml')}")
        seen[stem] = f
    return {f: out_dir / Path(f).stem for f in files}


def calibration_tasks(files, fit_args, out_dir: Path) -> list[Task]:
    """One task per data file; its output is ``STEM.toml`` and ``STEM.json`` in out_dir."""
    tasks = []
    for f, stem in _stem_paths(files, out_dir).items():
        source = os.path.abspath(f)
        toml, summary = stem.with_suffix(".toml"), stem.with_suffix(".json")

        def exists(toml=toml, summary=summary, source=source):
            try:
                d = json.loads(summary.read_text())
            except (OSError, ValueError):
                return False
            return toml.is_file() and d.get("source") == source and d.get("fit_args") == fit_args

        def save(result, toml=toml, summary=summary, source=source, name=f):
            text = result["params_text"]
            for tmp, real in ((result["temp_source"], source),
                              (result["temp_params"], os.path.abspath(toml))):
                text = text.replace(json.dumps(tmp)[1:-1], json.dumps(real)[1:-1])
            write_bytes(toml, text.encode())
            d = dict(result["summary"], source=source, file=name, fit_args=fit_args,
                     written=[str(toml)])
            write_bytes(summary, json.dumps(d, indent=1).encode())
            return d

        def load(summary=summary):
            return json.loads(summary.read_text())

        try:
            data = Path(f).read_bytes()
        except OSError as exc:
            raise StudyError(f"{f}: cannot read the data file ({exc.strerror})") from None
        tasks.append(Task(Path(f).stem, fit_file, (f, data, list(fit_args)), (), exists, save,
                          load))
    return tasks


def table_row(d: dict) -> dict:
    """One row of the batch table from a file's summary (SI units)."""
    return {"file": d["file"], "law": d["law"], "arms": d.get("arms", ""),
            "n_points": d["n_points"], "omega_min": d["omega_range"][0],
            "omega_max": d["omega_range"][1], "rmsd_storage_pct": d["rmsd_storage_pct"],
            "rmsd_loss_pct": d["rmsd_loss_pct"], "rmsd_pct": d["rmsd_pct"],
            "zero_shear_viscosity": d["zero_shear_viscosity"], "beta": d["beta"],
            "bond_params": json.dumps(d["bond_params"])}


def write_table(rows, path: Path) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    w.writerows(rows)
    return write_bytes(path, buf.getvalue().encode())


def run_batch(client, files, fit_args, out_dir, retries=2, timeout=None, progress=True,
              stream=None):
    """Fit every file on ``client``; return (Outcome, rows in file order, table path or None)."""
    out_dir = Path(out_dir)
    tasks = calibration_tasks(files, fit_args, out_dir)
    outcome = run_tasks(client, tasks, retries=retries, timeout=timeout, progress=progress,
                        label="calibrate", stream=stream)
    if not outcome.complete:
        return outcome, [], None
    rows = [table_row(t.load()) for t in tasks]
    return outcome, rows, write_table(rows, out_dir / TABLE)


def main(argv) -> int:
    """``tibpm calibrate FILES... [--scheduler A] [--workers N] [--out-dir DIR]``: 0 when every
    file is fitted, 1 when some failed (the others are kept), 2 on bad input."""
    from tibpm.analysis.calibrate import build_parser
    from tibpm.analysis.rheodata import read_micro_macro_factor

    files, fit_args, own = split_argv(argv)
    args = _own_parser().parse_args(files + own)
    bad = [t for t in fit_args if t.split("=", 1)[0] in NOT_IN_BATCH]
    if bad:
        return _usage(f"{bad[0]}: not with several files; parameter files go to --out-dir "
                      f"{args.out_dir} (STEM.toml, STEM.json, {TABLE})")
    if not files:
        return _usage("no data file given")
    try:
        build_parser().parse_args([files[0], *fit_args])
    except Exception as exc:  # the single-file parser's usage errors
        return _usage(str(exc))
    if "--beta-from" in fit_args:   # the record is on this machine: send its β instead
        i = fit_args.index("--beta-from")
        fit_args[i:i + 2] = ["--beta", repr(read_micro_macro_factor(fit_args[i + 1]))]
    stream = sys.stderr
    try:
        with connect(args.scheduler, args.workers) as client:
            if not args.quiet:
                print(describe_client(client), file=stream, flush=True)
            outcome, rows, table = run_batch(client, files, fit_args, args.out_dir,
                                             args.retries, args.timeout, not args.quiet, stream)
    except StudyError as exc:
        print(f"tibpm calibrate: error: {exc}", file=sys.stderr)
        return 2
    if not outcome.complete:
        for key, err in outcome.failed.items():
            print(f"  failed: {key}: {err}", file=sys.stderr)
        print(f"tibpm calibrate: error: {len(outcome.failed)} of {len(files)} file(s) failed; "
              "the others are in " + str(Path(args.out_dir).resolve()), file=sys.stderr)
        return 1
    print(f"{'file':30s} {'law':8s} {'arms':>4s} {'RMSD G′ %':>10s} {'RMSD G″ %':>10s} "
          f"{'η0 [Pa·s]':>12s}")
    for r in rows:
        print(f"{r['file'][-30:]:30s} {r['law']:8s} {str(r['arms']):>4s} "
              f"{r['rmsd_storage_pct']:10.4g} {r['rmsd_loss_pct']:10.4g} "
              f"{r['zero_shear_viscosity']:12.6g}")
    print(f"table written: {table}")
    return 0


def _usage(msg: str) -> int:
    print(f"tibpm calibrate: error: {msg}", file=sys.stderr)
    return 2
