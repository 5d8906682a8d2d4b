"""Output places: checked before any work, what a run does to an existing record, snapshots
that cannot be written."""

import pytest

from tibpm.cli.main import main


def _no_work(*a, **k):
    raise AssertionError("work started before the output place was checked")


@pytest.mark.parametrize("place", ["afile", "afile/sub"])
def test_sweep_out_that_cannot_take_records_exits_2_before_a_cluster(tmp_path, capsys,
                                                                     monkeypatch, place):
    from tibpm.study import cluster

    (tmp_path / "afile").write_text("not a folder\n")
    monkeypatch.setattr(cluster, "connect", _no_work)
    out = str(tmp_path / place)
    rc = main(["sweep", "free_vibration", "--over", "run.samples=10,20", "--out", out])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err and out in err and "Traceback" not in err


@pytest.mark.parametrize("place", ["afile", "afile/sub"])
def test_scene_run_out_that_cannot_take_a_record_exits_2_before_taichi(tmp_path, capsys,
                                                                       monkeypatch, place):
    from tibpm import runtime

    (tmp_path / "afile").write_text("not a folder\n")
    monkeypatch.setattr(runtime, "init_taichi", _no_work)
    out = str(tmp_path / place)
    rc = main(["scene", "run", "free_vibration", "--out", out])
    err = capsys.readouterr().err
    assert rc == 2 and "--out" in err and out in err and "Traceback" not in err


def test_scene_run_over_an_existing_record_says_so_on_one_line_first(tmp_path, capsys,
                                                                     monkeypatch):
    from tibpm import runtime

    def stop(*a, **k):
        raise RuntimeError("stopped before the work")

    (tmp_path / "free_vibration.nc").write_bytes(b"an earlier record")
    monkeypatch.setattr(runtime, "init_taichi", stop)
    main(["scene", "run", "free_vibration", "--out", str(tmp_path)])
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "replaces" in ln]
    assert len(lines) == 1 and str(tmp_path / "free_vibration.nc") in lines[0]


def test_scene_run_into_an_empty_folder_warns_of_no_replacement(tmp_path, capsys, monkeypatch):
    from tibpm import runtime

    def stop(*a, **k):
        raise RuntimeError("stopped before the work")

    monkeypatch.setattr(runtime, "init_taichi", stop)
    main(["scene", "run", "free_vibration", "--out", str(tmp_path)])
    assert "replaces" not in capsys.readouterr().err


class _StillSim:
    """What :class:`Snapshots` reads of a simulation: the clock, positions, velocities and the
    bond forces (two particles, one bond)."""

    dt = 1e-3

    def __init__(self):
        import numpy as np

        self.time = 0.0
        self.state = np.zeros((2, 3))

    @property
    def x(self):
        return self

    v = x

    def to_numpy(self):
        return self.state.copy()

    def bond_forces(self):
        import numpy as np

        return {"force": np.zeros((1, 3)), "normal": np.zeros(1)}


def test_vtk_snapshots_that_cannot_be_written_warn_once_and_the_run_goes_on(tmp_path, capsys):
    import numpy as np

    from tibpm.scenes.cup import Snapshots

    (tmp_path / "afile").write_text("not a folder\n")
    snaps = Snapshots([0.0, 0.5, 1.0], np.zeros((2, 3)), np.ones(2), np.array([0]),
                      np.array([1]), vtk_dir=tmp_path / "afile" / "vtk")
    sim = _StillSim()
    for t in (0.0, 0.5, 1.0):
        sim.time = t
        snaps.offer(sim)
    err = capsys.readouterr().err
    assert snaps.time == [0.0, 0.5, 1.0] and len(snaps.position) == 3
    assert err.count("warning") == 1 and "VTK" in err and str(tmp_path / "afile") in err


def test_scene_list_descriptions_end_at_a_whole_word(capsys):
    import tomllib

    from tibpm.scenes.loader import packaged_scenes

    assert main(["scene", "list"]) == 0
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines()
             if ln.startswith("  ")}
    for name, path in packaged_scenes().items():
        with open(path, "rb") as fh:
            full = " ".join(str(tomllib.load(fh).get("description", "")).split())
        shown = lines[name].split(None, 1)[1].removesuffix(" …") if full else ""
        assert full.startswith(shown) and full[len(shown):len(shown) + 1] in ("", " "), name
