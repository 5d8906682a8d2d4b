"""Readers of oscillatory rheometer data (no Taichi).

Three sources, chosen from the file name (or ``fmt=``):

* a table (``.csv``, ``.tsv``, ``.txt``, ``.dat``, anything else), as instrument software
  exports it: one or several blocks (TA TRIOS ``[step]`` sections, Anton Paar RheoCompass
  intervals), each a header line naming the columns, optionally a units row under it
  (``rad/s  Pa  Pa`` or ``[1/s]  [Pa]``), then rows; title and metadata lines between blocks
  are skipped. Columns are found by name and unit (:mod:`tibpm.analysis.rheocolumns`): ω or
  f (Hz), and G′, G″, or |G*| with the phase angle or tan δ, or η′, η″; other columns are
  ignored. Units come from the header (``G' [kPa]``, ``freq_Hz``), the units row, or the
  ``omega_unit``/``modulus_unit`` options, which override both. Without a header the first
  three columns are ω, G', G'' (rad/s and Pa unless the options say otherwise; ``meta
  ["assumed"]`` says so). Separators: semicolon, tab, comma or whitespace (decimal commas
  where the comma is not the separator); text in UTF-8, UTF-16 or latin-1; lines starting
  with ``#``, ``%`` or ``!`` are comments (a commented header line just above the data is used
  as the header).
* RepTate ``.tts`` / ``.osc``: a parameter line ``key=value;...`` first, then a table as above
  (without a header: ω [rad/s], G' [Pa], G'' [Pa] in the first three columns).
* ``.nc``: a record of the tibpm rheometer scene, an xarray Dataset with coordinate ``omega``
  [rad/s] and variables ``storage_modulus`` and ``loss_modulus`` [Pa] (a ``units`` attribute is
  honoured), and optionally a scalar ``micro_macro_factor`` (variable or global attribute).

Rows are sorted by ω.  A row that is non-numeric, incomplete, non-finite or non-positive is an
error naming the file and line (record index for netCDF), unless ``drop_bad=True``: then it is
dropped with one ``UserWarning`` listing the dropped lines. ``meta["rows"]`` says where each
row came from, ``meta["blocks"]`` the blocks read.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tibpm.analysis.rheocolumns import (MODULUS_UNITS, OMEGA_UNITS, Columns, RheoDataError,
                          expected_header, modulus_factor, omega_factor, parse_header,
                          read_units_row, temperature_kelvin)
from tibpm.laws.params import plain

__all__ = ["RheoData", "RheoDataError", "read_rheo", "read_micro_macro_factor",
           "OMEGA_UNITS", "MODULUS_UNITS"]

_COMMENT = ("#", "%", "!")


@dataclass
class RheoData:
    """Oscillatory data, SI units, sorted by ω.

    omega : (m,) angular frequency [rad/s]; storage, loss : (m,) G', G'' [Pa];
    micro_macro_factor : β of a tibpm rheometer record, or None; source : the file;
    meta : format-specific extras (RepTate parameters, column names, dropped lines,
    ``row_block``: the block (0, 1, ...) of each row); temperature : (m,) [K] of each row
    from a temperature column (NaN where a row has none), or None without one.
    """

    omega: np.ndarray
    storage: np.ndarray
    loss: np.ndarray
    micro_macro_factor: float | None = None
    source: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    temperature: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.omega.size)


# --------------------------------------------------------------------------- tables

def _delimiter(line: str) -> str | None:
    for d in (";", "\t", ","):  # ';' and tab first: '1,5;2,5' has decimal commas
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


class _Rows:
    """Collects good rows and bad-row reasons."""

    def __init__(self, path: str, drop_bad: bool):
        self.path, self.drop_bad = path, drop_bad
        self.w: list[float] = []
        self.gp: list[float] = []
        self.gpp: list[float] = []
        self.bad: list[str] = []
        self.where: list[str] = []
        self.temp: list[float] = []
        self.block: list[int] = []

    def bad_row(self, where: str, why: str) -> None:
        msg = f"{self.path}: {where}: {why}"
        if not self.drop_bad:
            raise RheoDataError(msg + " (use drop_bad / --drop-bad to skip bad rows)")
        self.bad.append(f"{where}: {why}")

    def add(self, where: str, values: dict[str, float], temperature: float = math.nan,
            block: int = 0) -> None:
        for name, v in values.items():
            if not math.isfinite(v):
                return self.bad_row(where, f"{name} = {plain(v)!r} is not finite")
            if v <= 0:
                return self.bad_row(where, f"{name} = {plain(v)!r} is not positive")
        self.w.append(values["omega"])
        self.where.append(where)
        self.gp.append(values["G'"])
        self.gpp.append(values["G''"])
        self.temp.append(temperature)
        self.block.append(block)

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
        meta["row_block"] = [self.block[n] for n in order] if self.block else [0] * w.size
        temp = np.array(self.temp, float)[order] if self.temp else np.full(w.size, np.nan)
        return RheoData(w[order], np.array(self.gp)[order], np.array(self.gpp)[order],
                        micro_macro_factor, self.path, meta,
                        None if np.all(np.isnan(temp)) else temp)


def _read_lines(path: str) -> list[str]:
    """The file's lines: UTF-8 (with or without a BOM), UTF-16 (with a BOM, or NUL bytes in
    the text) or latin-1 (any other bytes)."""
    try:
        with open(path, "rb") as fh:
            raw = fh.read()
    except OSError as exc:
        raise RheoDataError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        if raw[:2] in (b"\xff\xfe", b"\xfe\xff"):
            text = raw.decode("utf-16")
        elif b"\x00" in raw[:200]:
            text = raw.decode("utf-16-le" if raw[1:2] == b"\x00" else "utf-16-be")
        else:
            try:
                text = raw.decode("utf-8-sig")
            except UnicodeDecodeError:
                text = raw.decode("latin-1")
    except UnicodeDecodeError as exc:
        raise RheoDataError(f"{path}: not UTF-8, UTF-16 or latin-1 text ({exc})") from None
    return text.splitlines()


_LABEL = {"omega": "omega", "storage": "G'", "loss": "G''", "complex": "|G*|",
          "phase": "phase angle", "tan": "tan δ", "eta1": "η'", "eta2": "η''"}


def _number(s: str, decimal_comma: bool) -> float | None:
    """The number in a field, or None (decimal commas where the comma is not the separator)."""
    try:
        return _to_float(s.strip(), decimal_comma)
    except ValueError:
        return None


class _Block:
    """One measurement block: its columns, their factors to SI, its number (0, 1, ...) and the
    unit of its temperature column (when it has one)."""

    def __init__(self, cols: Columns, line: int, number: int = 0):
        self.cols, self.line, self.rows, self.factors = cols, line, 0, None
        self.number = number

    def start(self, path, omega_unit, modulus_unit):
        """Fix the factors to SI at the block's first row (after its units row)."""
        if self.factors is not None:
            return
        self.factors = self.cols.factors(omega_unit, modulus_unit)
        for kind, header in self.cols.factors(None, None).items():
            if self.cols.unit.get(kind) is not None and header != self.factors[kind]:
                option = omega_unit if kind == "omega" else modulus_unit
                warnings.warn(f"{path}: header says {kind} in {self.cols.unit[kind]!r}, option "
                              f"says {option!r}: using the option", UserWarning, stacklevel=5)


def _read_table(path: str, omega_unit: str | None, modulus_unit: str | None, drop_bad: bool,
                reptate: bool, temperature_unit: str = "C") -> RheoData:
    """Rows of every block of a text table; see the module docstring."""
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
        meta["reptate_parameters"] = {k.strip(): v.strip() for k, v in
                                      (item.split("=", 1) for item in first.split(";")
                                       if "=" in item)}
        start += 1
    blocks: list[_Block] = []
    block = None
    last_comment = None
    last_text = None  # (line number, fields, text) of the last text line before any block
    j = start
    while j < len(lines):
        line = lines[j]
        s = line.strip()
        j += 1
        if not s:
            continue
        if s.startswith(_COMMENT):
            last_comment = s.lstrip("#%! \t")
            continue
        delim = _delimiter(line)
        fields = _split(line, delim)
        omega_at = block.cols.index["omega"] if block else 0
        is_data = omega_at < len(fields) and _number(fields[omega_at], delim != ",") is not None
        if block is None and is_data:
            is_data = all(_number(f, delim != ",") is not None for f in fields if f)
        if not is_data:
            cols = parse_header(_split_header(line, delim), f"{path}: line {j}")
            if cols is not None:
                block = _Block(cols, j, len(blocks))
                blocks.append(block)
                k = j
                while k < len(lines) and not lines[k].strip():
                    k += 1
                below = _split(lines[k], delim) if k < len(lines) else []
                omega_cell = below[cols.index["omega"]] if cols.index["omega"] < len(below) \
                    else ""
                if below and _number(omega_cell, delim != ",") is None \
                        and read_units_row(cols, below, f"{path}: line {k + 1}"):
                    j = k + 1
            elif block is None:
                last_text = (j, fields, s)
            continue
        if block is None:  # data with no header: a commented header, else ω, G′, G″ in 1-3
            cols = None
            if last_comment:
                cols = parse_header(_split_header(last_comment, _delimiter(last_comment)),
                                    f"{path}: line {j - 1}")
            if cols is None and last_text is not None and len(last_text[1]) == len(fields) \
                    and not reptate:
                raise RheoDataError(f"{path}: line {last_text[0]}: header "
                                    f"{last_text[2][:80]!r} names no known column "
                                    f"(expected {expected_header()}; time-domain data: "
                                    "tibpm calibrate-time)")
            if cols is None:
                cols = Columns(index={"omega": 0, "storage": 1, "loss": 2},
                               unit={"omega": None, "storage": None, "loss": None},
                               pair=("storage", "loss"), where=path)
                if not reptate:
                    meta["assumed"] = (
                        f"{path}: no header: columns 1-3 taken as omega "
                        f"[{omega_unit or 'rad/s'}], G' and G'' [{modulus_unit or 'Pa'}]; give "
                        "a header line or --omega-unit and --modulus-unit if that is wrong")
            block = _Block(cols, j, len(blocks))
            blocks.append(block)
        block.start(path, omega_unit, modulus_unit)
        _add_row(rows, block, fields, delim, f"line {j}", temperature_unit)
    meta["blocks"] = [{"line": b.line, "rows": b.rows, "columns": list(b.cols.pair)}
                      for b in blocks]
    temp_units = {b.cols.unit.get("temperature") for b in blocks
                  if "temperature" in b.cols.index}
    if temp_units:
        meta["temperature_unit"] = ", ".join(sorted(u or f"{temperature_unit} (assumed)"
                                                    for u in temp_units))
    if blocks:
        meta["units_factor"] = blocks[0].factors
    return rows.finish(None, meta)


def _add_row(rows: _Rows, block: _Block, fields: list[str], delim, where: str,
             temperature_unit: str = "C"):
    cols = block.cols
    if len(fields) < cols.need:
        return rows.bad_row(where, f"{len(fields)} column(s), need {cols.need}: "
                                   f"{' '.join(fields)[:60]!r}")
    values = {}
    for kind in ("omega",) + cols.pair:
        raw = fields[cols.index[kind]]
        v = _number(raw, delim != ",")
        if v is None:
            return rows.bad_row(where, f"non-numeric {_LABEL[kind]} value {raw!r}")
        values[kind] = v * block.factors[kind]
    w, gp, gpp = cols.moduli(values)
    block.rows += 1
    temp = math.nan
    at = cols.index.get("temperature")
    if at is not None and at < len(fields):   # lenient: a blank or text cell is no temperature
        v = _number(fields[at], delim != ",")
        if v is not None and math.isfinite(v):
            unit = cols.unit.get("temperature") or temperature_unit
            temp = temperature_kelvin(v, unit, f"{rows.path}: {where}")
    rows.add(where, {"omega": w, "G'": gp, "G''": gpp}, temp, block.number)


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
    f = (omega_factor if kind == "omega" else modulus_factor)(str(unit), f"{path}: {var.name}")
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
        raise RheoDataError(f"{path}: micro_macro_factor = {plain(beta)!r} must be finite and > 0")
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
        wf = omega_factor(omega_unit, path) or _factor_from_attrs(ds["omega"], "omega", path)
        gpf = modulus_factor(modulus_unit, path) or _factor_from_attrs(ds["storage_modulus"],
                                                                        "modulus", path)
        gppf = modulus_factor(modulus_unit, path) or _factor_from_attrs(ds["loss_modulus"],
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
              modulus_unit: str | None = None, drop_bad: bool = False,
              temperature_unit: str = "C") -> RheoData:
    """Read oscillatory data from a table, a RepTate ``.tts``/``.osc`` file or a netCDF record.

    Parameters
    ----------
    path : the file.
    fmt : "table", "reptate" or "netcdf"; default from the extension (.nc, .tts/.osc, else table).
    omega_unit : "rad/s" or "Hz", overriding the header (the default without one: rad/s).
    modulus_unit : "Pa", "kPa", "MPa" or "GPa", overriding the header (default Pa).
    drop_bad : drop bad rows with a warning instead of raising.
    temperature_unit : "C" or "K", of a temperature column whose header gives no unit.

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
    return _read_table(path, omega_unit, modulus_unit, drop_bad, reptate=(fmt == "reptate"),
                       temperature_unit=temperature_unit)
