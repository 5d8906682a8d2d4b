"""Records: xarray Datasets written to netCDF, atomically.

Every variable carries ``units`` and ``long_name``; the global attributes hold the whole scene
(TOML text), the law and its parameters (JSON), the tibpm and Taichi versions, the arch and the
wall time. A record is written to ``NAME.nc.part`` and renamed, so an interrupted write leaves
either no file or a valid one.
"""

from __future__ import annotations

import json
import os
import platform
from datetime import datetime, timezone
from pathlib import Path

import numpy as np


def variable(dims, values, units: str, long_name: str, **attrs):
    """An xarray variable tuple with ``units`` and ``long_name``."""
    return (dims, np.asarray(values), {"units": units, "long_name": long_name, **attrs})


def provenance(scene, law=None, wall_time: float | None = None, **extra) -> dict:
    """Global attributes of a record (all str or numbers, as netCDF wants)."""
    from . import __version__
    from .runtime import taichi_info

    info = taichi_info()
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
        "scene_name": scene.runner,
        "scene_source": str(scene.source),
        "scene_toml": scene.to_toml(),
        "law": scene.law_name,
        "law_parameters": json.dumps(scene.law_params),
    }
    if law is not None:
        attrs["law_integrator"] = law.integrator
    if wall_time is not None:
        attrs["wall_time_s"] = float(wall_time)
    for k, v in extra.items():
        attrs[k] = v if isinstance(v, (str, int, float)) else json.dumps(v)
    return attrs


def write_record(ds, path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4) through a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    try:
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
