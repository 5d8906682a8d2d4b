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
