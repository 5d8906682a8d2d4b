"""``tibpm scene run --checkpoint-every`` and ``tibpm scene resume``: a rheometer sweep stopped
right after its first checkpoint (after the first of two frequencies) and resumed writes the
record an uninterrupted run writes (every variable equal but the wall times); bad checkpoints
are refused naming what is wrong (exit 2), nothing written.

Planted fault, once: the resume dropped the restored rows' stress arrays (zeros) and the
comparison failed on ``stress`` and the moduli."""

import json

import numpy as np
import pytest

from tibpm.scenes.checkpoints import Interval, SceneCheckpoints
from tibpm.scenes.schema import SceneError

SETS = ["packing.cells=[3, 3, 3]", "run.omega=[10.0, 30.0]", "run.periods=2.0",
        "run.skip_periods=1.0", "run.samples_per_period=16"]
ARGS = [a for s in SETS for a in ("--set", s)]
#: attributes that differ between two runs of one scene (wall times; the resumed record names
#: the checkpoint as its scene source)
CLOCK_ATTRS = {"created", "wall_time_s", "host", "beta_wall_time_s", "scene_source"}


def test_interval_syntax():
    assert Interval.parse("10min") == Interval(600.0, "wall_s")
    assert Interval.parse("2h") == Interval(7200.0, "wall_s")
    assert Interval.parse("500") == Interval(500.0, "steps")
    assert Interval.parse("0.5s") == Interval(0.5, "sim_s")
    for bad in ("ten", "-3", "0", "2.5", "10 parsecs"):
        with pytest.raises(SceneError, match=f"--checkpoint-every {bad!r}"):
            Interval.parse(bad)


def comparable(ds):
    ds = ds.drop_vars("wall_time")
    ds.attrs = {k: v for k, v in ds.attrs.items() if k not in CLOCK_ATTRS}
    return ds


def test_stopped_and_resumed_sweep_writes_the_uninterrupted_record(taichi, tmp_path, capsys,
                                                                    monkeypatch):
    import xarray as xr

    from tibpm.cli.main import main

    assert main(["scene", "run", "oscillatory_shear", "--quiet", "--out",
                 str(tmp_path / "whole")] + ARGS) == 0

    original = SceneCheckpoints.write

    def write_then_stop(self, phase, rows):
        original(self, phase, rows)
        raise KeyboardInterrupt("stopped after the first checkpoint")

    monkeypatch.setattr(SceneCheckpoints, "write", write_then_stop)
    out = tmp_path / "stopped"
    rc = main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(out),
               "--checkpoint-every", "1"] + ARGS)
    assert rc != 0 and "interrupted" in capsys.readouterr().err
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / "oscillatory_shear.checkpoint.npz"
    with np.load(checkpoint) as npz:
        assert len(json.loads(str(npz["meta"]))["rows"]) == 1
    with xr.open_dataset(out / "oscillatory_shear.nc") as partial:
        assert partial.attrs["partial"] == 1 and partial.sizes["omega"] == 1

    # bad checkpoints: refused by name, exit 2, the partial record untouched
    before = (out / "oscillatory_shear.nc").read_bytes()
    data = checkpoint.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 3])
    assert main(["scene", "resume", str(tmp_path / "cut.npz"), "--quiet"]) == 2
    assert "truncated or corrupt" in capsys.readouterr().err
    with np.load(checkpoint) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, "format_version": 99}))
    np.savez(tmp_path / "v99.npz", **arrays)
    assert main(["scene", "resume", str(tmp_path / "v99.npz"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "format version 99" in err and "Traceback" not in err
    assert (out / "oscillatory_shear.nc").read_bytes() == before
    assert not list(tmp_path.glob("*.nc"))

    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    assert not checkpoint.exists(), "the checkpoint of a finished run is left behind"
    whole = xr.load_dataset(tmp_path / "whole" / "oscillatory_shear.nc")
    resumed = xr.load_dataset(out / "oscillatory_shear.nc")
    assert resumed.attrs["partial"] == 0 and resumed.sizes["omega"] == 2
    xr.testing.assert_identical(comparable(whole), comparable(resumed))
