"""The one TOML writer (tibpm/io/toml_text.py): what it writes, tomllib reads back unchanged."""

import math
import tomllib

import numpy as np
import pytest

from tibpm.io.toml_text import TomlWriteError, dumps


def test_round_trip_of_awkward_values():
    doc = {"title": 'two\nlines, a "quote", a tab\t, a bell \x07 and a backslash \\',
           "n": np.int64(3), "x": np.float64(0.1), "big": 1e300, "inf": math.inf,
           "ninf": -math.inf, "flag": np.bool_(True), "none": None,
           "law": {"k": np.array([1.0, 2.5e-7]), "mu": [math.inf], "odd key": 1,
                   "sub": {"a": 1}}}
    back = tomllib.loads(dumps(doc, comment="first\nsecond"))
    assert back["title"] == doc["title"] and back["n"] == 3 and back["x"] == 0.1
    assert back["big"] == 1e300 and back["inf"] == math.inf and back["ninf"] == -math.inf
    assert back["flag"] is True and "none" not in back
    assert back["law"] == {"k": [1.0, 2.5e-7], "mu": [math.inf], "odd key": 1, "sub": {"a": 1}}


def test_nan_round_trips_and_objects_are_refused():
    assert math.isnan(tomllib.loads(dumps({"v": float("nan")}))["v"])
    with pytest.raises(TomlWriteError, match="law.k"):
        dumps({"law": {"k": object()}})
