"""Rheometer files as they come: the corpus in ``tests/data/rheometer/`` (written by
``make_files.py`` there) holds material 1 in the layouts instrument software exports; each is
read to the same (ω, G′, G″) within 1e-9 relative. What cannot be read is refused naming the
line and what was expected."""

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

from tibpm.analysis.rheodata import RheoDataError, read_rheo

DATA = Path(__file__).resolve().parents[1] / "data" / "rheometer"
_spec = importlib.util.spec_from_file_location("make_files", DATA / "make_files.py")
make_files = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_files)
FILES = sorted(make_files.layouts())


NUMBER = re.compile(r"-?\d+(?:[.,]\d+)?(?:[eE][-+]?\d+)?")


def _text(data: bytes) -> str:
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return data.decode("utf-16")
    try:
        return data.decode()
    except UnicodeDecodeError:
        return data.decode("latin-1")


def test_the_committed_corpus_is_what_the_script_writes(tmp_path):
    """The same text and layout; every number the same to 1e-12 relative (the script's moduli
    come from numpy, whose last digit may differ between builds)."""
    for path in make_files.write_all(tmp_path):
        new, old = _text(path.read_bytes()), _text((DATA / path.name).read_bytes())
        assert NUMBER.sub("#", new) == NUMBER.sub("#", old), path.name
        a, b = ([float(x.replace(",", ".")) for x in NUMBER.findall(t)] for t in (new, old))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0, err_msg=path.name)


@pytest.mark.parametrize("name", FILES)
def test_each_layout_reads_to_the_same_moduli(name):
    w, gp, gpp = make_files.truth()
    d = read_rheo(DATA / name)
    assert len(d) == w.size
    np.testing.assert_allclose(d.omega, w, rtol=1e-9, atol=0)
    np.testing.assert_allclose(d.storage, gp, rtol=1e-9, atol=0)
    np.testing.assert_allclose(d.loss, gpp, rtol=1e-9, atol=0)


def test_blocks_are_found_and_counted():
    d = read_rheo(DATA / "trios_utf16_blocks.txt")
    assert [b["rows"] for b in d.meta["blocks"]] == [6, 6]
    assert d.meta["blocks"][0]["columns"] == ["complex", "phase"]
    d = read_rheo(DATA / "rheocompass_intervals.txt")
    assert [b["rows"] for b in d.meta["blocks"]] == [6, 6]


def test_columns_are_found_by_name_not_position(tmp_path):
    p = tmp_path / "shuffled.csv"
    p.write_text("tan delta, G'' [kPa], T [°C], freq [Hz], G' [kPa]\n"
                 "0.5, 2.0, 25, 1.0, 4.0\n")
    d = read_rheo(p)
    assert d.omega[0] == pytest.approx(2 * np.pi, rel=1e-12)
    assert d.storage[0] == 4000.0 and d.loss[0] == 2000.0   # G′, G″ win over tan δ


def test_unknown_unit_in_a_units_row_is_refused_naming_the_line(tmp_path):
    p = tmp_path / "u.txt"
    p.write_text("omega\tG'\tG''\nrad/s\tPa\tpsi\n1\t2\t3\n")
    with pytest.raises(RheoDataError, match=r"u\.txt: line 2: unknown modulus unit 'psi'"):
        read_rheo(p)


def test_units_row_that_contradicts_the_header_is_refused(tmp_path):
    p = tmp_path / "c.txt"
    p.write_text("omega [rad/s]\tG' [Pa]\tG'' [Pa]\nrad/s\tkPa\tkPa\n1\t2\t3\n")
    with pytest.raises(RheoDataError, match="line 2: the units row says 'kPa'"):
        read_rheo(p)


def test_header_without_moduli_is_refused_saying_what_is_expected(tmp_path):
    p = tmp_path / "h.csv"
    p.write_text("# sweep\nomega [rad/s], eta' [Pa s]\n1, 2\n")
    with pytest.raises(RheoDataError, match=r"h\.csv: line 2: .*no column for G', G''"
                                            r".*\|G\*\| with phase angle or tan δ"):
        read_rheo(p)


def test_bad_value_in_a_block_names_the_line_and_column(tmp_path):
    p = tmp_path / "b.txt"
    p.write_text("[step]\nAngular frequency\tComplex modulus\tPhase angle\nrad/s\tPa\t°\n"
                 "1\t10\t45\n2\t12\tbad\n")
    with pytest.raises(RheoDataError, match=r"line 5: non-numeric phase angle value 'bad'"):
        read_rheo(p)
