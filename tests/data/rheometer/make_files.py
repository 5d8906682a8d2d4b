"""Write the rheometer-file corpus of this folder: material 1 (generalized Maxwell, the seed's
material, ``tibpm.analysis.viscoelastic.MATERIAL_1``) at 12 frequencies, 0.6-632.4 rad/s, in
the layouts instrument software exports. Every file reads back (``read_rheo``) to the same
(ω, G′, G″) within 1e-9 relative (``tests/analysis/test_rheometer_files.py``).

Regenerate with ``python tests/data/rheometer/make_files.py`` (the test checks that the
committed files are what this script writes).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
N = 12


def truth():
    """(ω rad/s, G′ Pa, G″ Pa), shape (N,) each."""
    from tibpm.analysis import viscoelastic as ve

    w = np.geomspace(0.6, 632.4, N)
    gp, gpp = ve.moduli("maxwell", ve.MATERIAL_1, w)
    return w, gp, gpp


def _r(x) -> str:
    return repr(float(x))


def _comma(x) -> str:
    return repr(float(x)).replace(".", ",")


def layouts() -> dict[str, tuple[str, str]]:
    """file name -> (text, encoding)."""
    w, gp, gpp = truth()
    mod, delta = np.hypot(gp, gpp), np.arctan2(gpp, gp)
    out = {}
    # RepTate .osc: parameter line, column names, units row
    lines = ["T=25;Mw=0;chem=material 1;", "w\tG'\tG''", "rad/s\tPa\tPa"]
    lines += [f"{_r(a)}\t{_r(b)}\t{_r(c)}" for a, b, c in zip(w, gp, gpp)]
    out["reptate_units_row.osc"] = ("\n".join(lines) + "\n", "utf-8")
    # latin-1 text with degree signs, tab separated, an extra temperature column
    lines = ["# material 1, 25 °C", "Temperature [°C]\tAngular frequency [rad/s]\t"
             "Storage modulus [Pa]\tLoss modulus [Pa]"]
    lines += [f"25.0\t{_r(a)}\t{_r(b)}\t{_r(c)}" for a, b, c in zip(w, gp, gpp)]
    out["latin1_degrees.txt"] = ("\n".join(lines) + "\n", "latin-1")
    # decimal commas with semicolons, frequency in Hz, moduli in kPa
    lines = ["Frequency [Hz];G' [kPa];G'' [kPa]"]
    lines += [f"{_comma(a / (2 * math.pi))};{_comma(b / 1e3)};{_comma(c / 1e3)}"
              for a, b, c in zip(w, gp, gpp)]
    out["semicolon_decimal_comma.csv"] = ("\r\n".join(lines) + "\r\n", "utf-8")
    # TA TRIOS text export: UTF-16, two [step] blocks, |G*| and phase angle in degrees
    half = N // 2
    lines = ["Filename\tmaterial1.tri", "Instrument name\tDHR", "Operator\ttibpm"]
    for step, sl in enumerate((slice(0, half), slice(half, N)), 1):
        lines += ["", "[step]", f"Frequency sweep (25 °C) - {step}",
                  "Angular frequency\tComplex modulus\tPhase angle\tTemperature\tStep time",
                  "rad/s\tPa\t°\t°C\ts"]
        lines += [f"{_r(a)}\t{_r(b)}\t{_r(math.degrees(c))}\t25.0\t{10.0 * n:.1f}"
                  for n, (a, b, c) in enumerate(zip(w[sl], mod[sl], delta[sl]))]
    out["trios_utf16_blocks.txt"] = ("\n".join(lines) + "\n", "utf-16")
    # Anton Paar RheoCompass: intervals, a leading empty column, units in brackets, tan δ
    lines = ["Project:\tmaterial 1", "Test:\tfrequency sweep"]
    for iv, sl in enumerate((slice(0, half), slice(half, N)), 1):
        lines += [f"Result:\tmaterial 1 ({iv})", f"Interval and data points:\t{iv}\t{half}",
                  "Interval data:\tPoint No.\tTime\tAngular Frequency\tComplex Shear Modulus"
                  "\tDamping Factor", "\t\t[s]\t[1/s]\t[Pa]\t[]"]
        lines += [f"\t{n + 1}\t{5.0 * n:.1f}\t{_r(a)}\t{_r(b)}\t{_r(math.tan(c))}"
                  for n, (a, b, c) in enumerate(zip(w[sl], mod[sl], delta[sl]))]
    out["rheocompass_intervals.txt"] = ("\n".join(lines) + "\n", "utf-8")
    # whitespace table: eta' and eta'' (mPa s), frequency in Hz
    lines = ["f [Hz]  eta' [Pa·s]  eta'' [mPa·s]"]
    lines += [f"{_r(a / (2 * math.pi))}  {_r(c / a)}  {_r(b / a * 1e3)}"
              for a, b, c in zip(w, gp, gpp)]
    out["eta_hz.dat"] = ("\n".join(lines) + "\n", "utf-8")
    # |G*| with phase angle in radians, CSV
    lines = ["omega [rad/s], |G*| [MPa], delta [rad]"]
    lines += [f"{_r(a)}, {_r(b / 1e6)}, {_r(c)}" for a, b, c in zip(w, mod, delta)]
    out["complex_phase_rad.csv"] = ("\n".join(lines) + "\n", "utf-8")
    return out


def write_all(folder: Path = HERE) -> list[Path]:
    paths = []
    for name, (text, encoding) in layouts().items():
        path = folder / name
        path.write_bytes(text.encode(encoding))
        paths.append(path)
    return paths


if __name__ == "__main__":
    for p in write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE):
        print(p)
