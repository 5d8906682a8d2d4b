"""Readers of oscillatory rheometer data (no Taichi).

Three sources, chosen from the file name (or ``fmt=``):

* a table (``.csv``, ``.tsv``, ``.txt``, ``.dat``, anything else): a header line naming the
  columns, then rows.  Columns are found by name: ``omega``/``w``/``ω`` (rad/s) or
  ``f``/``freq``/``frequency`` (Hz), ``G'``/``Gp``/``storage`` and ``G''``/``Gpp``/``loss``;
  other columns are ignored.  Units come from the header, in brackets or parentheses or as a
  suffix (``omega [rad/s], G' [kPa], G'' [kPa]``, ``freq_Hz``, ``G'_MPa``), or from the
  ``omega_unit``/``modulus_unit`` options, which override the header.  Without a header the
  first three columns are ω, G', G'' (rad/s and Pa unless the options say otherwise).
  Separators: comma, semicolon, tab or whitespace; lines starting with ``#``, ``%`` or ``!``
  are comments (a commented header line just above the data is used as the header).
* RepTate ``.tts`` / ``.osc``: a parameter line ``key=value;...`` first, then ω [rad/s],
  G' [Pa], G'' [Pa] in the first three columns (further columns ignored).
* ``.nc``: a record of the tibpm rheometer scene, an xarray Dataset with coordinate ``omega``
  [rad/s] and variables ``storage_modulus`` and ``loss_modulus`` [Pa] (a ``units`` attribute is
  honoured), and optionally a scalar ``micro_macro_factor`` (variable or global attribute).

Rows are sorted by ω.  A row that is non-numeric, incomplete, non-finite or non-positive is an
error naming the file and line (record index for netCDF), unless ``drop_bad=True``: then it is
dropped with one ``UserWarning`` listing the dropped lines.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["RheoData", "RheoDataError", "read_rheo", "read_micro_macro_factor",
           "OMEGA_UNITS", "MODULUS_UNITS"]

#: factor to rad/s
OMEGA_UNITS = {"rad/s": 1.0, "hz": 2.0 * math.pi}
_OMEGA_ALIASES = {"rad/s": "rad/s", "rad_s": "rad/s", "rads": "rad/s", "radps": "rad/s",
                  "rad.s-1": "rad/s", "rad s-1": "rad/s", "rad/sec": "rad/s", "1/s": "rad/s",
                  "s-1": "rad/s", "s^-1": "rad/s", "hz": "hz"}
#: factor to Pa
MODULUS_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9}

_COMMENT = ("#", "%", "!")


class RheoDataError(ValueError):
    """Rheometer data that cannot be read: the message names the file and the line."""


@dataclass
class RheoData:
    """Oscillatory data, SI units, sorted by ω.

    omega : (m,) angular frequency [rad/s]; storage, loss : (m,) G', G'' [Pa];
    micro_macro_factor : β of a tibpm rheometer record, or None; source : the file;
    meta : format-specific extras (RepTate parameters, column names, dropped lines).
    """

    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    micro_macro_factor: float | None = None
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.omega.size)


# --------------------------------------------------------------------------- units

def _omega_factor(unit: str | None, where: str) -> float | None:
    if unit is None:
        return None
    u = unit.strip().lower().replace("·", " ").replace("⁻¹", "-1")
    if u in _OMEGA_ALIASES:
        return OMEGA_UNITS[_OMEGA_ALIASES[u]]
    raise RheoDataError(f"{where}: unknown frequency unit {unit!r}; use rad/s or Hz")


def _modulus_factor(unit: str | None, where: str) -> float | None:
    if unit is None:
        return None
    u = unit.strip()
    if u == "mPa":
        return 1e-3
    if u.lower() in MODULUS_UNITS:
        return MODULUS_UNITS[u.lower()]
    raise RheoDataError(f"{where}: unknown modulus unit {unit!r}; use Pa, kPa, MPa or GPa")


_KNOWN_SUFFIX_UNITS = sorted(list(_OMEGA_ALIASES) + list(MODULUS_UNITS), key=len, reverse=True)


def _split_label(label: str) -> tuple[str, str | None]:
    """'G'' [kPa]' -> ("G''", 'kPa'); 'freq_Hz' -> ('freq', 'Hz')."""
    s = label.strip()
    m = re.match(r"^(.*?)\s*[\[\(]\s*([^\]\)]*?)\s*[\]\)]\s*$", s)
    if m:
        return m.group(1).strip(), m.group(2) or None
    low = s.lower()
    for u in _KNOWN_SUFFIX_UNITS:
        for sep in ("_", " ", "/"):
            if low.endswith(sep + u) and len(low) > len(u) + 1:
                return s[: -len(u) - 1].strip(), s[-len(u):]
    return s, None


def _kind(name: str) -> str | None:
    n = name.lower().replace("′", "'").replace("″", "''").replace('"', "''").replace("’", "'")
    n = re.sub(r"[\s_\-\.]", "", n)
    if n in ("g''", "gpp", "g2", "gloss", "loss", "lossmodulus", "gdoubleprime") \
            or n.startswith("lossmod"):
        return "loss"
    if n in ("g'", "gp", "g1", "gstorage", "storage", "storagemodulus", "gprime") \
            or n.startswith("storagemod"):
        return "storage"
    if n in ("omega", "w", "ω", "angularfrequency", "angfreq", "angularfreq", "omegarad"):
        return "omega"
    if n in ("f", "freq", "frequency", "nu"):
        return "freq"
    return None


# --------------------------------------------------------------------------- tables

def _delimiter(line: str) -> str | None:
    for d in (";", ",", "\t"):  # ';' first: '1,5;2,5' is semicolon-separated, decimal comma
        if d in line:
            return d
    return None  # whitespace


def _split(line: str, delim: str | None) -> list[str]:
    if delim is None:
        return line.split()
    return [f.strip() for f in line.split(delim)]


def _split_header(line: str, delim: str | None) -> list[str]:
    if delim is not None:
        return [f.strip() for f in line.split(delim)]
    out: list[str] = []
    for tok in line.split():
        if out and (tok[0] in "[(" or (out[-1].count("[") > out[-1].count("]"))
                    or (out[-1].count("(") > out[-1].count(")"))):
            out[-1] += " " + tok
        else:
            out.append(tok)
    return out


def _to_float(s: str, decimal_comma: bool) -> float:
    try:
        return float(s)
    except ValueError:
        if decimal_comma and "," in s:
            return float(s.replace(",", "."))
        raise


def _is_numeric_line(line: str) -> bool:
    fields = _split(line, _delimiter(line))
    try:
        [float(f) for f in fields if f]
    except ValueError:
        return False
    return bool(fields)


def _parse_header(fields: list[str], where: str) -> dict[str, tuple[int, str | None]] | None:
    cols: dict[str, tuple[int, str | None]] = {}
    for i, label in enumerate(fields):
        name, unit = _split_label(label)
        kind = _kind(name)
        if kind is None:
            continue
        if kind == "freq" and unit is not None and _omega_factor(unit, where) == 1.0:
            kind = "omega"  # 'frequency [rad/s]' is an angular frequency
        key = "omega" if kind in ("omega", "freq") else kind
        if key in cols:
            raise RheoDataError(f"{where}: two columns for {key} in the header: "
                                f"{fields[cols[key][0]]!r} and {label!r}")
        if kind == "freq" and unit is None:
            unit = "Hz"
        cols[key] = (i, unit)
    if not cols:
        return None
    missing = [k for k in ("omega", "storage", "loss") if k not in cols]
    if missing:
        raise RheoDataError(f"{where}: header {fields!r} has no column for {', '.join(missing)} "
                            "(expected omega [rad/s] or freq [Hz], G', G'')")
    return cols


class _Rows:
    """Collects good rows and bad-row reasons."""

    def __init__(self, path: str, drop_bad: bool):
        self.path, self.drop_bad = path, drop_bad
        self.w: list[float] = []
        self.gp: list[float] = []
        self.gpp: list[float] = []
        self.bad: list[str] = []
        self.where: list[str] = []

    def bad_row(self, where: str, why: str) -> None:
        msg = f"{self.path}: {where}: {why}"
        if not self.drop_bad:
            raise RheoDataError(msg + " (use drop_bad / --drop-bad to skip bad rows)")
        self.bad.append(f"{where}: {why}")

    def add(self, where: str, values: dict[str, float]) -> None:
        for name, v in values.items():
            if not math.isfinite(v):
                return self.bad_row(where, f"{name} = {v!r} is not finite")
            if v <= 0:
                return self.bad_row(where, f"{name} = {v!r} is not positive")
        self.w.append(values["omega"])
        self.where.append(where)
        self.gp.append(values["G'"])
        self.gpp.append(values["G''"])

    def finish(self, micro_macro_factor=None, meta=None) -> RheoData:
        if self.bad:
            shown = "; ".join(self.bad[:10]) + (f"; ... ({len(self.bad)} in all)"
                                                if len(self.bad) > 10 else "")
            warnings.warn(f"{self.path}: dropped {len(self.bad)} bad row(s): {shown}",
                          UserWarning, stacklevel=3)
        if not self.w:
            raise RheoDataError(f"{self.path}: no valid data rows")
        w = np.array(self.w, dtype=float)
        order = np.argsort(w, kind="stable")
        meta = dict(meta or {})
        meta["dropped"] = list(self.bad)
        meta["rows"] = [self.where[n] for n in order]  # where each (sorted) row came from
        return RheoData(w[order], np.array(self.gp)[order], np.array(self.gpp)[order],
                        micro_macro_factor, self.path, meta)


def _read_lines(path: str) -> list[str]:
    try:
        with open(path, "r", encoding="utf-8-sig", errors="strict") as fh:
            return fh.read().splitlines()
    except UnicodeDecodeError:
        with open(path, "r", encoding="latin-1") as fh:
            return fh.read().splitlines()
    except OSError as exc:
        raise RheoDataError(f"{path}: cannot read: {exc.strerror or exc}") from None


def _read_table(path: str, omega_unit: str | None, modulus_unit: str | None, drop_bad: bool,
                reptate: bool) -> RheoData:
    lines = _read_lines(path)
    rows = _Rows(path, drop_bad)
    meta: dict[str, Any] = {}
    start = 0
    if reptate:
        while start < len(lines) and not lines[start].strip():
            start += 1
        if start == len(lines):
            raise RheoDataError(f"{path}: empty file")
        first = lines[start].strip()
        if "=" not in first:
            raise RheoDataError(f"{path}: line {start + 1}: a RepTate file starts with a "
                                f"parameter line 'key=value;...', got {first[:60]!r}")
        for item in first.split(";"):
            if "=" in item:
                k, v = item.split("=", 1)
                meta[k.strip()] = v.strip()
        meta = {"reptate_parameters": meta}
        start += 1
    # find the header (or the first data line)
    cols = None
    header_delim = "unset"
    last_comment = None
    i = start
    while i < len(lines):
        s = lines[i].strip()
        if not s:
            i += 1
            continue
        if s.startswith(_COMMENT):
            last_comment = s.lstrip("#%! \t")
            i += 1
            continue
        if _is_numeric_line(s):
            if last_comment and not _is_numeric_line(last_comment):
                try:
                    cols = _parse_header(_split_header(last_comment, _delimiter(last_comment)),
                                         f"{path}: line {i}")
                except RheoDataError:
                    cols = None
        else:
            delim = _delimiter(s)
            fields = _split_header(s, delim)
            cols = _parse_header(fields, f"{path}: line {i + 1}")
            if cols is None and not reptate:
                raise RheoDataError(
                    f"{path}: line {i + 1}: header {s[:80]!r} names no known column "
                    "(expected omega [rad/s] or freq [Hz], G', G'')")
            meta["header"] = fields
            header_delim = delim
            i += 1
        break
    if cols is None:
        cols = {"omega": (0, None), "storage": (1, None), "loss": (2, None)}
        if not reptate:
            meta["assumed"] = (
                f"{path}: no header: columns 1-3 taken as omega [{omega_unit or 'rad/s'}], "
                f"G' and G'' [{modulus_unit or 'Pa'}]; give a header line or --omega-unit and "
                "--modulus-unit if that is wrong")
    where0 = f"{path}"
    wf = _omega_factor(omega_unit, where0) or _omega_factor(cols["omega"][1], where0) or 1.0
    mf_opt = _modulus_factor(modulus_unit, where0)
    gpf = mf_opt or _modulus_factor(cols["storage"][1], where0) or 1.0
    gppf = mf_opt or _modulus_factor(cols["loss"][1], where0) or 1.0
    for name, (_, unit) in cols.items():
        opt = omega_unit if name == "omega" else modulus_unit
        if unit is not None and opt is not None:
            f_hdr = (_omega_factor if name == "omega" else _modulus_factor)(unit, where0)
            f_opt = (_omega_factor if name == "omega" else _modulus_factor)(opt, where0)
            if f_hdr != f_opt:
                warnings.warn(f"{path}: header says {name} in {unit!r}, option says {opt!r}: "
                              "using the option", UserWarning, stacklevel=3)
    meta["units_factor"] = {"omega": wf, "storage": gpf, "loss": gppf}
    need = max(c[0] for c in cols.values()) + 1
    delim = None if header_delim == "unset" else header_delim
    for j in range(i, len(lines)):
        s = lines[j].strip()
        where = f"line {j + 1}"
        if not s or s.startswith(_COMMENT):
            continue
        if delim is None:
            delim = _delimiter(s)
        fields = _split(s, delim)
        if len(fields) < need:
            rows.bad_row(where, f"{len(fields)} column(s), need {need}: {s[:60]!r}")
            continue
        vals = {}
        problem = None
        for name, key, fac in (("omega", "omega", wf), ("G'", "storage", gpf),
                               ("G''", "loss", gppf)):
            raw = fields[cols[key][0]]
            try:
                vals[name] = _to_float(raw, delim == ";") * fac
            except ValueError:
                problem = f"non-numeric {name} value {raw!r}"
                break
        if problem is not None:
            rows.bad_row(where, problem)
            continue
        rows.add(where, vals)
    return rows.finish(None, meta)


# --------------------------------------------------------------------------- netCDF

def _open_dataset(path: str):
    try:
        import xarray as xr
    except ImportError as exc:  # pragma: no cover
        raise RheoDataError(f"{path}: reading netCDF needs xarray ({exc})") from None
    try:
        return xr.open_dataset(path)
    except FileNotFoundError:
        raise RheoDataError(f"{path}: no such file") from None
    except Exception as exc:  # xarray raises many kinds
        raise RheoDataError(f"{path}: cannot open as netCDF: {exc}") from None


def _factor_from_attrs(var, kind: str, path: str) -> float:
    unit = var.attrs.get("units")
    if unit is None:
        return 1.0
    f = (_omega_factor if kind == "omega" else _modulus_factor)(str(unit), f"{path}: {var.name}")
    return float(f)


def _beta_from_dataset(ds, path: str) -> float | None:
    if "micro_macro_factor" in ds.variables:
        v = ds["micro_macro_factor"]
        if v.size != 1:
            raise RheoDataError(f"{path}: micro_macro_factor must be a scalar, has shape {v.shape}")
        beta = float(v.values.reshape(()))
    elif "micro_macro_factor" in ds.attrs:
        try:
            beta = float(ds.attrs["micro_macro_factor"])
        except (TypeError, ValueError):
            raise RheoDataError(f"{path}: micro_macro_factor attribute "
                                f"{ds.attrs['micro_macro_factor']!r} is not a number") from None
    else:
        return None
    if not (math.isfinite(beta) and beta > 0):
        raise RheoDataError(f"{path}: micro_macro_factor = {beta!r} must be finite and > 0")
    return beta


def _read_netcdf(path: str, omega_unit, modulus_unit, drop_bad: bool) -> RheoData:
    ds = _open_dataset(path)
    try:
        for name in ("omega", "storage_modulus", "loss_modulus"):
            if name not in ds.variables:
                raise RheoDataError(f"{path}: no variable {name!r} (a tibpm rheometer record has "
                                    "coordinate omega and variables storage_modulus, loss_modulus)")
        w = np.asarray(ds["omega"].values, dtype=float).ravel()
        gp = np.asarray(ds["storage_modulus"].values, dtype=float).ravel()
        gpp = np.asarray(ds["loss_modulus"].values, dtype=float).ravel()
        if not (w.size == gp.size == gpp.size):
            raise RheoDataError(f"{path}: omega, storage_modulus, loss_modulus sizes differ: "
                                f"{w.size}, {gp.size}, {gpp.size}")
        wf = _omega_factor(omega_unit, path) or _factor_from_attrs(ds["omega"], "omega", path)
        gpf = _modulus_factor(modulus_unit, path) or _factor_from_attrs(ds["storage_modulus"],
                                                                        "modulus", path)
        gppf = _modulus_factor(modulus_unit, path) or _factor_from_attrs(ds["loss_modulus"],
                                                                         "modulus", path)
        beta = _beta_from_dataset(ds, path)
        meta = {"attrs": dict(ds.attrs)}
    finally:
        ds.close()
    rows = _Rows(path, drop_bad)
    for i in range(w.size):
        rows.add(f"record index {i}", {"omega": w[i] * wf, "G'": gp[i] * gpf, "G''": gpp[i] * gppf})
    return rows.finish(beta, meta)


def read_micro_macro_factor(path: str | os.PathLike) -> float:
    """β (``micro_macro_factor``) of a tibpm rheometer record (netCDF variable or attribute)."""
    path = os.fspath(path)
    ds = _open_dataset(path)
    try:
        beta = _beta_from_dataset(ds, path)
    finally:
        ds.close()
    if beta is None:
        raise RheoDataError(f"{path}: holds no micro_macro_factor (variable or attribute)")
    return beta


# --------------------------------------------------------------------------- entry point

def read_rheo(path: str | os.PathLike, *, fmt: str | None = None, omega_unit: str | None = None,
              modulus_unit: str | None = None, drop_bad: bool = False) -> RheoData:
    """Read oscillatory data from a table, a RepTate ``.tts``/``.osc`` file or a netCDF record.

    Parameters
    ----------
    path : the file.
    fmt : "table", "reptate" or "netcdf"; default from the extension (.nc, .tts/.osc, else table).
    omega_unit : "rad/s" or "Hz", overriding the header (the default without one: rad/s).
    modulus_unit : "Pa", "kPa", "MPa" or "GPa", overriding the header (default Pa).
    drop_bad : drop bad rows with a warning instead of raising.

    Returns
    -------
    RheoData with omega [rad/s], storage and loss [Pa], shape (m,), sorted by omega.

    Raises
    ------
    RheoDataError (a ValueError) naming the file and the line.
    """
    path = os.fspath(path)
    if fmt is None:
        ext = os.path.splitext(path)[1].lower()
        fmt = {".nc": "netcdf", ".nc4": "netcdf", ".tts": "reptate", ".osc": "reptate"}.get(
            ext, "table")
    if fmt not in ("table", "reptate", "netcdf"):
        raise RheoDataError(f"{path}: unknown format {fmt!r}; use table, reptate or netcdf")
    if not os.path.exists(path):
        raise RheoDataError(f"{path}: no such file")
    if fmt == "netcdf":
        return _read_netcdf(path, omega_unit, modulus_unit, drop_bad)
    return _read_table(path, omega_unit, modulus_unit, drop_bad, reptate=(fmt == "reptate"))
