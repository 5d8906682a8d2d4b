"""Columns of rheometer tables found by name and unit, and turned into (ω, G′, G″) (no Taichi).

A header cell is a name and an optional unit: ``G' [kPa]``, ``Storage modulus (Pa)``,
``freq_Hz``, or a name alone with its unit in a units row below (``rad/s  Pa  Pa``, or
``[rad/s]  [Pa]``). The quantities known (any spelling below, case and spaces ignored):

=========  ==================================================  ============================
kind       names                                               units (default)
=========  ==================================================  ============================
omega      omega, w, ω, angular frequency                      rad/s, Hz (rad/s)
freq       f, freq, frequency                                  Hz, rad/s (Hz)
storage    G', Gp, storage modulus                             Pa, kPa, MPa, GPa, mPa (Pa)
loss       G'', Gpp, loss modulus                              as storage
complex    |G*|, G*, complex modulus                           as storage
phase      δ, delta, phase angle                               °, deg, rad (°)
tan        tan δ, tan(delta), loss factor                      1 (dimensionless)
eta1       η', eta', dynamic viscosity                         Pa·s, mPa·s, kPa·s (Pa·s)
eta2       η'', eta''                                          as eta1
temp       temperature, temp, sample temperature, T [°C]       °C, C, degC, K
=========  ==================================================  ============================

A temperature column is optional (it does not make a line a header on its own): it is read
per row, in K (:func:`temperature_kelvin`), for master curves of sweeps at several
temperatures in one file.

G′ and G″ come from the first pair present, in this order: (G′, G″); (|G*|, δ):
G′ = |G*| cos δ, G″ = |G*| sin δ; (|G*|, tan δ): G′ = |G*|/√(1 + tan²δ), G″ = G′ tan δ;
(η′, η″): G′ = ω η″, G″ = ω η′; (G′, tan δ): G″ = G′ tan δ.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

__all__ = ["RheoDataError", "Columns", "OMEGA_UNITS", "MODULUS_UNITS", "omega_factor",
           "modulus_factor", "split_label", "parse_header", "read_units_row",
           "temperature_kelvin"]


class RheoDataError(ValueError):
    """Rheometer data that cannot be read: the message names the file and the line."""


#: factor to SI of each unit, per quantity (spaces and · are ignored; a unit not matched
#: exactly is matched ignoring case, the first listed winning: "mpa" is MPa, only "mPa" milli)
UNITS = {
    "frequency": {"rad/s": 1.0, "rad_s": 1.0, "rads": 1.0, "radps": 1.0, "rad.s-1": 1.0,
                  "rads-1": 1.0, "rad/sec": 1.0, "1/s": 1.0, "s-1": 1.0, "s^-1": 1.0,
                  "Hz": 2.0 * math.pi},
    "modulus": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "mPa": 1e-3},
    "viscosity": {"Pas": 1.0, "Pa.s": 1.0, "kPas": 1e3, "kPa.s": 1e3, "mPas": 1e-3,
                  "mPa.s": 1e-3},
    "angle": {"°": math.pi / 180, "deg": math.pi / 180, "degree": math.pi / 180,
              "degrees": math.pi / 180, "rad": 1.0},
    "dimensionless": {"": 1.0, "1": 1.0, "-": 1.0, "–": 1.0, "()": 1.0},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0},
    "compliance": {"1/Pa": 1.0, "Pa-1": 1.0, "1/kPa": 1e-3, "kPa-1": 1e-3, "1/MPa": 1e-6,
                   "MPa-1": 1e-6, "1/GPa": 1e-9, "GPa-1": 1e-9},
    "force": {"N": 1.0, "mN": 1e-3, "kN": 1e3},
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "µm": 1e-6, "um": 1e-6},
}
_HINT = {"frequency": "rad/s or Hz", "modulus": "Pa, kPa, MPa or GPa",
         "viscosity": "Pa·s, mPa·s or kPa·s", "angle": "° (deg) or rad",
         "dimensionless": "none (dimensionless)", "time": "s, ms, min or h",
         "compliance": "1/Pa, 1/kPa, 1/MPa or 1/GPa", "force": "N, mN or kN",
         "length": "m, mm, cm or µm"}
#: factor to rad/s, factor to Pa (the common ones, by their usual names)
OMEGA_UNITS = {"rad/s": 1.0, "hz": 2.0 * math.pi}
MODULUS_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9}


def unit_factor(quantity: str, unit: str | None, where: str) -> float | None:
    """Factor to SI of ``unit`` for ``quantity`` (a key of :data:`UNITS`); None when no unit
    is given. Raises :class:`RheoDataError` naming ``where`` and the units known."""
    if unit is None:
        return None
    table = UNITS[quantity]
    u = re.sub(r"[\s·⋅*]", "", unit.strip()).replace("⁻¹", "-1")
    if u in table:
        return table[u]
    for key, factor in table.items():
        if key.lower() == u.lower():
            return factor
    what = "tan δ" if quantity == "dimensionless" else quantity
    raise RheoDataError(f"{where}: unknown {what} unit {unit!r}; use {_HINT[quantity]}")


#: offset to K of each temperature unit (spaces ignored)
TEMPERATURE_UNITS = {"C": 273.15, "°C": 273.15, "degC": 273.15, "degreesC": 273.15,
                     "K": 0.0}


def temperature_kelvin(value: float, unit: str, where: str) -> float:
    """``value`` in ``unit`` (°C, C, degC or K) in K; RheoDataError naming ``where`` for
    another unit."""
    u = re.sub(r"\s", "", unit.strip().strip("[]()"))
    for key, offset in TEMPERATURE_UNITS.items():
        if key.lower() == u.lower():
            return value + offset
    raise RheoDataError(f"{where}: unknown temperature unit {unit!r}; use °C (C) or K")


def omega_factor(unit: str | None, where: str) -> float | None:
    """Factor to rad/s of a frequency unit (None: no unit given)."""
    return unit_factor("frequency", unit, where)


def modulus_factor(unit: str | None, where: str) -> float | None:
    """Factor to Pa of a modulus unit (None: no unit given; ``mPa`` is milli-, not mega-)."""
    return unit_factor("modulus", unit, where)


#: the pairs that give G′, G″, in order of preference
PAIRS = (("storage", "loss"), ("complex", "phase"), ("complex", "tan"), ("eta1", "eta2"),
         ("storage", "tan"))
_EXPECTED = ("omega [rad/s] or freq [Hz], and G', G'' (or |G*| with phase angle or tan δ, "
             "or η', η'')")


_QUANTITY = {"omega": "frequency", "freq": "frequency", "storage": "modulus", "loss": "modulus",
             "complex": "modulus", "phase": "angle", "tan": "dimensionless",
             "eta1": "viscosity", "eta2": "viscosity"}
_DEFAULT_FACTOR = {"omega": 1.0, "freq": 2.0 * math.pi, "storage": 1.0, "loss": 1.0,
                   "complex": 1.0, "phase": math.pi / 180, "tan": 1.0, "eta1": 1.0, "eta2": 1.0}
_DEFAULT_UNIT = {"omega": "rad/s", "freq": "Hz", "storage": "Pa", "loss": "Pa", "complex": "Pa",
                 "phase": "°", "tan": "1", "eta1": "Pa·s", "eta2": "Pa·s"}


def _is_unit(text: str) -> bool:
    """Whether ``text`` is a unit tibpm knows (of any quantity, temperatures included)."""
    if re.sub(r"\s", "", text).lower() in {k.lower() for k in TEMPERATURE_UNITS}:
        return True
    for quantity in _QUANTITY.values():
        try:
            unit_factor(quantity, text, "")
            return True
        except RheoDataError:
            pass
    return False


_KNOWN_SUFFIX_UNITS = sorted([k.lower() for k in UNITS["frequency"]] + list(MODULUS_UNITS),
                             key=len, reverse=True)


def split_label(label: str) -> tuple[str, str | None]:
    """'G'' [kPa]' -> ("G''", 'kPa'); 'freq_Hz' -> ('freq', 'Hz'); 'tan(delta)' stays a name
    (parentheses hold a unit only when it is one)."""
    s = label.strip()
    m = re.match(r"^(.*?)\s*([\[\(])\s*([^\]\)]*?)\s*[\]\)]\s*$", s)
    if m and m.group(1) and (m.group(2) == "[" or _is_unit(m.group(3))):
        return m.group(1).strip(), m.group(3) or None
    low = s.lower()
    for u in _KNOWN_SUFFIX_UNITS:
        for sep in ("_", " ", "/"):
            if low.endswith(sep + u) and len(low) > len(u) + 1:
                return s[: -len(u) - 1].strip(), s[-len(u):]
    return s, None


_NAMES = {
    "loss": ("g''", "gpp", "g2", "gloss", "loss", "lossmodulus", "gdoubleprime",
             "lossshearmodulus"),
    "storage": ("g'", "gp", "g1", "gstorage", "storage", "storagemodulus", "gprime",
                "storageshearmodulus"),
    "complex": ("g*", "|g*|", "gstar", "|gstar|", "complexmodulus", "complexshearmodulus",
                "|complexmodulus|", "complexmodulus|g*|"),
    "phase": ("δ", "delta", "phase", "phaseangle", "phaseshiftangle", "lossangle"),
    "tan": ("tanδ", "tandelta", "tand", "tan(δ)", "tan(delta)", "lossfactor", "dampingfactor",
            "losstangent", "lossfactortanδ"),
    "eta1": ("η'", "eta'", "etap", "etaprime", "dynamicviscosity", "η'dynamicviscosity"),
    "eta2": ("η''", "eta''", "etapp", "etadoubleprime", "outofphaseviscosity"),
    "omega": ("omega", "w", "ω", "angularfrequency", "angfreq", "angularfreq", "omegarad"),
    "freq": ("f", "freq", "frequency", "nu"),
    "temperature": ("temperature", "temp", "sampletemperature", "temperaturesample",
                    "oscillationtemperature"),
}
_BY_NAME = {n: kind for kind, names in _NAMES.items() for n in names}


def kind_of(name: str) -> str | None:
    """The quantity a column name stands for (see the module table), or None."""
    n = name.lower().replace("′", "'").replace("″", "''").replace('"', "''").replace("’", "'")
    n = re.sub(r"[\s_\-\.:]", "", n)
    if n in _BY_NAME:
        return _BY_NAME[n]
    if n.startswith("lossmod"):
        return "loss"
    if n.startswith("storagemod"):
        return "storage"
    return None


@dataclass
class Columns:
    """Where each quantity of a block is (column index) and its unit (None: not given)."""

    index: dict = field(default_factory=dict)
    unit: dict = field(default_factory=dict)
    pair: tuple = ()
    where: str = ""

    @property
    def need(self) -> int:
        """Fields a data row must have."""
        return max(self.index[k] for k in ("omega",) + self.pair) + 1

    def factors(self, omega_unit: str | None, modulus_unit: str | None) -> dict:
        """Factor to SI of each used quantity; the options override the header's units."""
        out = {}
        for kind in ("omega",) + self.pair:
            unit = self.unit.get(kind)
            quantity = self.unit.get("_omega_kind", "omega") if kind == "omega" else kind
            option = omega_unit if kind == "omega" else (
                modulus_unit if kind in ("storage", "loss", "complex") else None)
            if option is not None:
                out[kind] = unit_factor(_QUANTITY[quantity], option, self.where)
            elif unit is not None:
                out[kind] = unit_factor(_QUANTITY[quantity], unit, self.where)
            else:
                out[kind] = _DEFAULT_FACTOR[quantity]
        return out

    def assumed(self) -> list[str]:
        """The default units taken for columns whose unit nobody gave."""
        return [f"{kind} [{_DEFAULT_UNIT[self.unit.get('_omega_kind', kind)]}]"
                for kind in ("omega",) + self.pair if self.unit.get(kind) is None]

    def moduli(self, v: dict) -> tuple[float, float, float]:
        """(ω rad/s, G′ Pa, G″ Pa) from one row's values in SI (keys: the used kinds)."""
        w = v["omega"]
        a, b = self.pair
        if self.pair == ("storage", "loss"):
            return w, v["storage"], v["loss"]
        if self.pair == ("complex", "phase"):
            return w, v["complex"] * math.cos(v["phase"]), v["complex"] * math.sin(v["phase"])
        if self.pair == ("complex", "tan"):
            gp = v["complex"] / math.sqrt(1.0 + v["tan"] ** 2)
            return w, gp, gp * v["tan"]
        if self.pair == ("eta1", "eta2"):
            return w, w * v["eta2"], w * v["eta1"]
        return w, v["storage"], v["storage"] * v["tan"]


def parse_header(fields: list[str], where: str) -> Columns | None:
    """The columns a header line names; None when it names fewer than two known quantities
    (a title or a metadata line). Raises when it names some but not enough."""
    cols = Columns(where=where)
    for i, label in enumerate(fields):
        name, unit = split_label(label)
        kind = kind_of(name)
        if kind is None and name.strip() == "T" and unit is not None and _is_unit(unit) \
                and re.sub(r"\s", "", unit).lower() in {k.lower() for k in TEMPERATURE_UNITS}:
            kind = "temperature"   # 'T [°C]', 'T (K)'
        if kind is None:
            continue
        if kind == "freq" and unit is not None and omega_factor(unit, where) == 1.0:
            kind = "omega"  # 'frequency [rad/s]' is an angular frequency
        key = "omega" if kind in ("omega", "freq") else kind
        if key == "temperature" and unit is not None and unit.lower() in ("s", "min", "h"):
            continue  # not a temperature: e.g. 'temp. time [s]'
        if key in cols.index:
            if key == "omega":
                raise RheoDataError(f"{where}: two frequency columns in the header: "
                                    f"{fields[cols.index[key]]!r} and {label!r}")
            continue  # the first of two alike (e.g. two δ columns) is used
        cols.index[key] = i
        cols.unit[key] = unit
        if key == "omega":
            cols.unit["_omega_kind"] = kind
    known = [k for k in cols.index if k != "temperature"]
    if len(known) < 2:
        return None
    cols.pair = next((p for p in PAIRS if all(k in cols.index for k in p)), ())
    if "omega" not in cols.index or not cols.pair:
        missing = "a frequency column" if "omega" not in cols.index else "G', G''"
        raise RheoDataError(f"{where}: header {fields!r} has no column for {missing} "
                            f"(expected {_EXPECTED})")
    return cols


def read_units_row(cols: Columns, fields: list[str], where: str) -> bool:
    """Take the units of the used columns from a units row (``rad/s Pa Pa`` or
    ``[rad/s] [Pa] [Pa]``); False when ``fields`` is not a units row."""
    units = {}
    for kind in ("omega",) + cols.pair:
        i = cols.index[kind]
        text = fields[i].strip() if i < len(fields) else ""
        units[kind] = (text[1:-1].strip() if text[:1] in "[(" and text[-1:] in "])"
                       else text) or None
    unknown = [k for k, u in units.items() if u is not None and not _is_unit(u)]
    if len(unknown) == len([u for u in units.values() if u is not None]):
        return False  # no unit at all: not a units row
    for kind in unknown:  # a units row with a unit tibpm does not know: say which
        quantity = cols.unit.get("_omega_kind", "omega") if kind == "omega" else kind
        unit_factor(_QUANTITY[quantity], units[kind], where)
    if "temperature" in cols.index and cols.index["temperature"] < len(fields) \
            and cols.unit.get("temperature") is None:
        text = fields[cols.index["temperature"]].strip().strip("[]()").strip()
        cols.unit["temperature"] = text or None
    for kind, unit in units.items():
        if unit is None:
            continue
        if cols.unit.get(kind) is not None and cols.unit[kind] != unit:
            raise RheoDataError(f"{where}: the units row says {unit!r} for column "
                                f"{cols.index[kind] + 1}, its header says {cols.unit[kind]!r}")
        if kind == "omega" and cols.unit.get("_omega_kind") == "freq" \
                and omega_factor(unit, where) == 1.0:
            cols.unit["_omega_kind"] = "omega"
        cols.unit[kind] = unit
    return True


def expected_header() -> str:
    """What a header must name, for error messages."""
    return _EXPECTED
