"""Reading records: their status, the law parameters, the moduli table and the log–log plot,
and where the notebook finds a record (no Taichi)."""

from __future__ import annotations

import os
from pathlib import Path

from tibpm.analysis.record_views import law_parameters, plot_record, record_status, summary

__all__ = ["MAIN_RECORD", "find_record", "law_parameters", "moduli_table", "plot_moduli",
           "record_status"]

#: the record the README's main job writes (``tibpm scene run oscillatory_shear``)
MAIN_RECORD = Path("out") / "oscillatory_shear.nc"


def find_record(start=None, name: Path = MAIN_RECORD, command: str | None = None) -> Path:
    """The record a notebook reads: ``$TIBPM_RECORD`` if set, else ``name`` (default
    ``out/oscillatory_shear.nc``) in ``start`` (default: the working directory, a notebook's own
    folder under jupyter) or in the nearest folder above it. Raises FileNotFoundError saying
    which ``command`` makes it (default the main job's) or how to name one."""
    command = command or "tibpm scene run oscillatory_shear"
    env = os.environ.get("TIBPM_RECORD")
    if env:
        if not Path(env).is_file():
            raise FileNotFoundError(f"TIBPM_RECORD = {env!r}: no such file (`{command}` in the "
                                    f"checkout writes {name})")
        return Path(env)
    here = Path(start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / name).is_file():
            return folder / name
    raise FileNotFoundError(
        f"no record {name} in {here} or any folder above it: run `{command}` in the checkout "
        f"(it writes {name}), or set TIBPM_RECORD to a record's path")


def moduli_table(ds) -> str:
    """Plain-text table of a rheometer record (a sweep's: one per combination of its swept
    keys): the status, then ω, G′ and G″ simulated (÷β) and analytic, error."""
    return summary(ds)


def plot_moduli(ds, path):
    """Log–log PNG of G′ and G″ (simulated ÷ β, and the law's) against ω."""
    return plot_record(ds, path)
