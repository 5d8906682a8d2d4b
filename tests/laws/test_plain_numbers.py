"""Messages print plain numbers: a value that arrives as a numpy scalar or array (a fit's
result, a column of a data file) is named as ``-0.00099`` or ``[1.0, 2.0]``, never as
``np.float64(-0.00099)`` or ``array([...])``. No Taichi."""

import numpy as np
import pytest

from tibpm.analysis.fit_common import CalibrationError
from tibpm.laws import make_law
from tibpm.laws.params import plain

NUMPY_WORDS = ("np.", "array(", "float64", "int64")


def _plain_text(message: str):
    assert not any(w in message for w in NUMPY_WORDS), message


def test_plain_turns_numpy_values_into_python_ones():
    assert repr(plain(np.float64(-0.00099))) == "-0.00099"
    assert repr(plain([np.float64(1.5), np.int64(2)])) == "[1.5, 2]"
    assert repr(plain(np.array([1.0, 2.0]))) == "[1.0, 2.0]"
    assert plain({"k": (np.float64(3.0),)}) == {"k": (3.0,)}
    assert plain("text") == "text"


def test_a_law_parameter_from_numpy_is_named_as_a_plain_number():
    with pytest.raises(ValueError) as exc:
        make_law("maxwell", {"k": np.array([1e3]), "mu": np.array([1.0]),
                             "k_e": np.float64(-0.00099)})
    assert "got -0.00099" in str(exc.value)
    _plain_text(str(exc.value))
    with pytest.raises(ValueError) as exc:
        make_law("maxwell", {"k": np.array([1e3, 2e3]), "mu": np.array([1.0]), "k_e": 0.0})
    assert "[1000.0, 2000.0]" in str(exc.value)
    _plain_text(str(exc.value))


def test_a_bad_data_row_is_named_with_plain_numbers(tmp_path, capsys):
    from tibpm.analysis.fit_common import _check_data
    from tibpm.analysis.time_domain import fit_relaxation
    from tibpm.cli.calibrate_time import main as calibrate_time

    t = np.geomspace(1e-6, 1e2, 20)
    g = 1e4 * np.exp(-t)
    t[3] = -0.00099
    with pytest.raises(CalibrationError) as exc:
        fit_relaxation(t, g)
    assert "time = -0.00099" in str(exc.value)
    _plain_text(str(exc.value))
    with pytest.raises(CalibrationError) as exc:
        _check_data(np.array([1.0, 2.0]), np.array([1.0, -0.00099]), np.array([1.0, 1.0]))
    assert "= -0.00099" in str(exc.value)
    _plain_text(str(exc.value))
    path = tmp_path / "neg.csv"
    np.savetxt(path, np.c_[t, g], delimiter=",", header="time [s],G(t) [Pa]", comments="")
    assert calibrate_time([str(path)]) == 2
    err = capsys.readouterr().err
    assert "-0.00099" in err
    _plain_text(err)
