"""The memory a scene needs, estimated from its packing before anything is allocated."""

import time

import pytest

from tibpm.cli.main import main
from tibpm.scenes import build
from tibpm.scenes.loader import load_scene


def test_a_packing_beyond_the_machine_is_refused_before_any_allocation(tmp_path, capsys,
                                                                       monkeypatch):
    from tibpm.sample import packing

    def no_allocation(*a, **k):
        raise AssertionError("the packing was allocated")

    monkeypatch.setattr(packing, "cubic_lattice", no_allocation)
    monkeypatch.setattr(build, "cubic_lattice", no_allocation)
    t0 = time.perf_counter()
    rc = main(["scene", "run", "free_vibration", "--set", "packing.cells=[1000,1000,1000]",
               "--out", str(tmp_path)])
    seconds = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err
    assert "1e+09 particles" in err and "GiB" in err and "this machine has" in err
    assert seconds < 1.0, seconds   # bound: a time limit (refused before any work), not an accuracy
    assert not list(tmp_path.iterdir())


def test_a_packing_near_the_machine_is_warned_about(monkeypatch):
    n, nb = build.estimated_counts({"kind": "cubic", "cells": [4, 4, 4]})
    assert (n, nb) == (64, 192)
    need = n * build.BYTES_PER_PARTICLE + nb * build.BYTES_PER_BOND
    monkeypatch.setattr(build, "machine_memory", lambda: 1.5 * need)
    scene = load_scene("free_vibration", ["packing.cells=[4,4,4]"])
    assert any("this machine has" in w for w in scene.warnings)


def test_a_small_packing_gives_no_memory_warning():
    scene = load_scene("free_vibration", ["packing.cells=[4,4,4]"])
    assert not any("this machine has" in w for w in scene.warnings)


def test_a_text_file_named_stl_is_refused_naming_wall_0_stl(tmp_path, capsys):
    bad = tmp_path / "bad.stl"
    bad.write_text("solid x\n")
    scene = tmp_path / "s.toml"
    scene.write_text(f'scene = "free_vibration"\n[[wall]]\nkind = "mesh"\nstl = "{bad}"\n')
    rc = main(["scene", "describe", str(scene)])
    err = capsys.readouterr().err
    assert rc == 2 and "wall[0].stl" in err and "Traceback" not in err
