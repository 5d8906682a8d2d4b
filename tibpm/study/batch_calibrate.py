"""Batch calibration: one fit per data file, as tasks on a dask client.

Every data file is fitted on a worker by ``fit_file(name, data, fit_args)``, the single-file
calibration the caller passes in (``tibpm calibrate NAME FIT_ARGS --out P.toml --json``), which
returns the JSON summary and the parameter file's text; the client writes ``DIR/STEM.toml``
(the parameter file) and ``DIR/STEM.json`` (the summary, the source and the fit options) and,
once every file is done, ``DIR/calibration_table.csv`` with one row per file. The data file's
bytes travel with the task, so the workers need not see the client's disk. A batch run again
skips the files whose parameter file and summary exist for the same source and options.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Callable

from tibpm.study.cluster import StudyError, Task, run_tasks, write_bytes

TABLE = "calibration_table.csv"
COLUMNS = ("file", "law", "arms", "n_points", "omega_min", "omega_max", "rmsd_storage_pct",
           "rmsd_loss_pct", "rmsd_pct", "zero_shear_viscosity", "beta", "bond_params")

#: fit_file(name, data bytes, fit argv) -> {"summary": dict, "params_text": str,
#: "temp_source": path, "temp_params": path}: one file's fit, run on a worker.
FitFile = Callable[[str, bytes, list], dict]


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


def calibration_tasks(files, fit_args, out_dir: Path, fit_file: FitFile) -> list[Task]:
    """One task per data file, ``fit_file(name, data, fit_args)``; its output is ``STEM.toml``
    and ``STEM.json`` in out_dir."""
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


def saved_summary(out_dir, stem: str) -> dict:
    """The summary ``STEM.json`` a fit left in ``out_dir`` (its ``warnings`` among them), or {}."""
    try:
        return json.loads((Path(out_dir) / f"{stem}.json").read_text())
    except (OSError, ValueError):
        return {}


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
              stream=None, *, fit_file: FitFile):
    """Fit every file on ``client`` with ``fit_file`` and the fit argv ``fit_args``; return
    (Outcome, rows in file order, table path or None)."""
    out_dir = Path(out_dir)
    tasks = calibration_tasks(files, fit_args, out_dir, fit_file)
    outcome = run_tasks(client, tasks, retries=retries, timeout=timeout, progress=progress,
                        label="calibrate", stream=stream)
    if not outcome.complete:
        return outcome, [], None
    rows = [table_row(t.load()) for t in tasks]
    return outcome, rows, write_table(rows, out_dir / TABLE)
