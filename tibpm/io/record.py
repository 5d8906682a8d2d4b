"""Records: xarray Datasets written to netCDF, atomically, never lost.

Every variable carries ``units`` and ``long_name``; the global attributes hold the whole scene
(TOML text that ``tomllib`` reads back), the scene's name and its runner, the law and its
parameters (strict JSON: infinite values as the strings ``"inf"``/``"-inf"``), the warnings the
scene's load gave (``warnings``, a JSON list, when there are any), the tibpm and
Taichi versions, the arch, the wall time and the status (``complete``, or a partial record's
``unstable: …``, ``interrupted: …``, ``failed: …`` with ``partial = 1``).

The output folder is checked and created before the work (:func:`prepare_output`); a record is
written to ``NAME.nc.part`` and renamed, so an interrupted write leaves either no file or a
valid one, and a write that fails anyway goes to a fallback file in the temporary folder
(:func:`write_record` says where). A runner declares each variable once in a
:class:`RecordBuilder`, which makes the Dataset with these attributes; :class:`KeptRecord`
writes whatever a scene has when it stops early.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

PARTIAL_STATES = ("unstable", "interrupted", "failed")


def source_text(source) -> str:
    """A scene's source as a record states it: a packaged scene's file relative to the
    installed package's parent (``tibpm/scenes/NAME.toml``, the same on every machine), any
    other as given."""
    import tibpm

    path = Path(str(source))
    package = Path(tibpm.__file__).resolve().parent
    try:
        return path.resolve().relative_to(package.parent).as_posix()
    except (ValueError, OSError):
        return str(source)


@contextlib.contextmanager
def dask_unimported():
    """Keep xarray from importing dask in the block while this process has not imported it.

    xarray looks for dask arrays in every array a Dataset is made of (importing ``dask.array``)
    and ``to_netcdf`` asks dask for its scheduler (importing ``dask.distributed``) and a load
    checks each array again, also when no array is a dask one: 0.7 s of CPU of the 5.8 s main
    job, and 0.2 s more at the process's exit. While dask has not been imported, no array of a
    record can be a dask array, so for the block dask reads as not installed (xarray then
    takes the path it takes without dask, writing the same file), and afterwards xarray's
    caches of that answer are emptied: a later use of dask in the process finds it as usual.
    A no-op when dask is imported already (a sweep's process, a dask worker) or inside another
    such block."""
    if "dask" in sys.modules:
        yield
        return
    sys.modules["dask"] = None   # importing dask now raises ImportError; find_spec gives None
    _forget_no_dask()            # and xarray asks find_spec again
    try:
        yield
    finally:
        if "dask" in sys.modules and sys.modules["dask"] is None:
            del sys.modules["dask"]
        _forget_no_dask()


def _forget_no_dask():
    """Empty xarray's caches of whether dask is installed (each skipped where xarray has
    none)."""
    pycompat = sys.modules.get("xarray.namedarray.pycompat")
    cached = getattr(pycompat, "_cached_duck_array_modules", None)
    if isinstance(cached, dict):
        cached.pop("dask", None)
    for module, name in (("xarray.namedarray.utils", "module_available"),
                         ("xarray.namedarray.parallelcompat", "list_chunkmanagers")):
        clear = getattr(getattr(sys.modules.get(module), name, None), "cache_clear", None)
        if clear is not None:
            clear()


class OutputError(ValueError):
    """An output place that cannot take a record; the message names it."""


def variable(dims, values, units: str, long_name: str, **attrs):
    """An xarray variable tuple with ``units`` and ``long_name``."""
    return (dims, np.asarray(values), {"units": units, "long_name": long_name, **attrs})


def json_attr(value) -> str:
    """Strict JSON text of ``value`` (non-finite floats as "inf", "-inf", "nan")."""
    def safe(v):
        if isinstance(v, dict):
            return {k: safe(x) for k, x in v.items()}
        if isinstance(v, (list, tuple, np.ndarray)):
            return [safe(x) for x in v]
        if isinstance(v, (float, np.floating)) and not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        if isinstance(v, np.generic):
            return v.item()
        return v

    return json.dumps(safe(value), allow_nan=False)


def provenance(scene, law=None, wall_time: float | None = None, **extra) -> dict:
    """Global attributes of a record (all str or numbers, as netCDF wants)."""
    from tibpm import __version__
    from tibpm.runtime import taichi_info

    info = taichi_info()
    status = str(extra.pop("status", "complete"))
    attrs = {
        "title": f"tibpm {scene.runner} record",
        "Conventions": "CF-1.10",
        "source": f"tibpm {__version__}",
        "tibpm_version": __version__,
        "taichi_version": info.get("taichi_version", "not started"),
        "arch": info.get("arch", "none"),
        "precision": info.get("precision", "none"),
        "host": platform.node(),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "scene_name": scene.name,
        "scene_runner": scene.runner,
        "scene_source": source_text(scene.source),
        "scene_toml": scene.to_toml(),
        "law": scene.law_name,
        "law_parameters": json_attr(scene.law_params),
        "status": status,
        "partial": int(status.split(":")[0] in PARTIAL_STATES),
    }
    if law is not None:
        attrs["law_integrator"] = law.integrator
    if getattr(scene, "warnings", None):   # what the terminal was told before the run
        attrs["warnings"] = json_attr(list(scene.warnings))
    if wall_time is not None:
        attrs["wall_time_s"] = float(wall_time)
    for k, v in extra.items():
        attrs[k] = v if isinstance(v, (str, int, float)) else json_attr(v)
    return attrs


def column(rows, key: str, dtype=float) -> np.ndarray:
    """(len(rows),) array of ``row[key]`` over the dicts ``rows`` (dtype None: numpy's own)."""
    return np.array([row[key] for row in rows], dtype)


class RecordBuilder:
    """The Dataset of one scene record: each variable declared once, with its dims, values,
    units and long_name; :meth:`dataset` adds the global attributes of :func:`provenance`.
    Variables and coordinates keep the order in which they are added."""

    def __init__(self, scene, law=None):
        self.scene, self.law = scene, law
        self.data_vars: dict = {}
        self.coords: dict = {}

    def add(self, name: str, dims, values, units: str, long_name: str, **attrs):
        """A data variable; ``values`` has one axis per entry of ``dims`` (() for a scalar)."""
        self.data_vars[name] = variable(dims, values, units, long_name, **attrs)

    def add_scalars(self, table: dict):
        """Scalar variables from ``{name: (value, units, long_name)}``."""
        for name, (value, units, long_name) in table.items():
            self.add(name, (), value, units, long_name)

    def add_declared(self, declared: dict):
        """Variables already made with :func:`variable`, ``{name: (dims, values, attrs)}``."""
        self.data_vars.update(declared)

    def add_coord(self, name: str, values, units: str, long_name: str):
        """The coordinate of dimension ``name``: (n,) ``values``."""
        self.coords[name] = variable(name, values, units, long_name)

    def add_labels(self, name: str, labels, long_name: str):
        """The coordinate of dimension ``name``: text ``labels`` (units "1")."""
        self.coords[name] = (name, np.array(labels), {"long_name": long_name, "units": "1"})

    def dataset(self, status: str, wall_time: float | None = None, **attrs):
        """The ``xarray.Dataset``: the variables added, :func:`provenance` of the scene and law
        with ``status``, ``wall_time`` (s) and the extra attributes ``attrs``."""
        import xarray as xr

        with dask_unimported():
            return xr.Dataset(self.data_vars, coords=self.coords,
                              attrs=provenance(self.scene, self.law, wall_time, status=status,
                                               **attrs))


def record_path(out_dir, scene) -> Path:
    """``OUT/NAME.nc``, NAME the scene's own name (the stem of the scene file run)."""
    return Path(out_dir) / f"{scene.name}.nc"


def check_output(out_dir) -> Path:
    """Check, creating nothing, that ``out_dir`` is a folder or can be made one where files
    can be written (its nearest existing ancestor a writable folder). Raises
    :class:`OutputError` naming the folder and the reason."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {str(out)!r}: is a file, not a folder")
    probe = out.absolute()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise OutputError(f"--out {str(out)!r}: {str(probe)!r} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"--out {str(out)!r}: cannot write in {str(probe)!r}")
    return out


def prepare_output(out_dir) -> Path:
    """Create ``out_dir`` if needed and check that a file can be written there, before any
    work. Raises :class:`OutputError` naming the folder and the reason."""
    out = check_output(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".tibpm-probe-"):
            pass
    except OSError as exc:
        raise OutputError(f"--out {str(out)!r}: cannot write there "
                          f"({exc.strerror or exc})") from None
    return out


def fallback_path(path) -> Path:
    """Where a record goes when its own place fails: the temporary folder, a unique name."""
    stamp = datetime.now().strftime("%Y%m%dT%H%M%S")
    fd, name = tempfile.mkstemp(prefix=f"tibpm-{Path(path).stem}-{stamp}-", suffix=".nc")
    os.close(fd)
    return Path(name)


def _write_atomic(ds, path: Path) -> Path:
    tmp = path.with_name(path.name + ".part")
    try:
        with dask_unimported():
            ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_record(ds, path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4) through a temporary file and an atomic rename; return
    the path written. If that fails, the record goes to :func:`fallback_path`, a line on stderr
    names both places, and the fallback's path is returned."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return _write_atomic(ds, path)
    except (OSError, RuntimeError) as exc:  # netCDF4 raises both
        spare = fallback_path(path)
        _write_atomic(ds, spare)
        print(f"tibpm: warning: could not write {path} ({exc}); the record is in {spare}",
              file=sys.stderr, flush=True)
        return spare


def load_record(path):
    """The record at ``path`` read into memory (an ``xarray.Dataset``, the file closed), dask
    left unimported (:func:`dask_unimported`)."""
    import xarray as xr

    with dask_unimported(), xr.open_dataset(path) as ds:
        return ds.load()


def stop_status(exc: BaseException, explain=None) -> str:
    """The status of a record kept after ``exc`` stopped its run; ``explain(exc)``, when
    given, words an instability (e.g. with the scene keys to change)."""
    if isinstance(exc, KeyboardInterrupt):
        signal_name = getattr(exc, "signal_name", None)   # a checkpointed stop on a signal
        return (f"interrupted: {signal_name}, checkpoint written" if signal_name
                else "interrupted: Ctrl-C (KeyboardInterrupt)")
    if type(exc).__name__ == "InstabilityError":
        text = explain(exc) if explain is not None else str(exc)
        return "unstable: " + " ".join(text.split("\n"))
    return f"failed: {type(exc).__name__}: {exc}"


class KeptRecord:
    """Write a scene's record however its run ends.

    ``with KeptRecord(path, build, explain) as kept: ...``: on leaving, ``build(status)`` makes the
    Dataset of what was done and it is written (:func:`write_record`); ``kept.path`` is the
    file written. When the block raises, the status says why (:func:`stop_status`), the
    exception gets ``record_path`` (the partial record, or None when none could be written),
    and it propagates.
    """

    def __init__(self, path, build, explain=None):
        self.target, self.build, self.path = Path(path), build, None
        self.explain = explain

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        status = "complete" if exc is None else stop_status(exc, self.explain)
        if exc is None:
            self.path = write_record(self.build(status), self.target)
            return False
        try:
            self.path = write_record(self.build(status), self.target)
        except Exception as write_exc:  # keep the first error; say the record is lost
            print(f"tibpm: warning: no record written ({type(write_exc).__name__}: "
                  f"{write_exc})", file=sys.stderr, flush=True)
        exc.record_path = self.path
        return False
