"""Records are never lost or falsely claimed, and they rerun.

Output place checked before Taichi starts; a failed write goes to a fallback file; a run that
stops early (instability in the β run, Ctrl-C) keeps a record marked partial and the CLI names
it; a record is named after the scene file run and says scene and runner; the scene TOML in a
record reads back and ``--from-record`` reruns it to the same numbers."""

import json
import math
import os
import tomllib

import numpy as np
import pytest

# the smallest rheometer that runs in a second once compiled
SMALL_RHEOMETER = ["packing.cells=[3, 3, 3]", "run.omega=[10.0]", "run.periods=2.0",
                   "run.skip_periods=1.0", "run.samples_per_period=16"]


def _replace_run(monkeypatch, name: str, run):
    """The registered runner ``name`` with ``run`` in place of its own (the registry holds
    each runner's declaration, so patching the module's function would not reach it)."""
    import dataclasses

    from tibpm.scenes import RUNNERS

    monkeypatch.setitem(RUNNERS, name, dataclasses.replace(RUNNERS[name], run=run))


def _no_run(monkeypatch):
    """Make any scene run fail loudly: the checks under test must come first."""
    def refuse(*a, **k):
        raise AssertionError("the run started before the output was checked")

    _replace_run(monkeypatch, "free_vibration", refuse)


@pytest.mark.parametrize("kind", ["proc", "file", "under_file"])
def test_bad_output_place_refused_before_the_run(tmp_path, capsys, monkeypatch, kind):
    from tibpm.cli.main import main

    _no_run(monkeypatch)
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = {"proc": "/proc/nope", "file": str(afile), "under_file": str(afile / "sub")}[kind]
    rc = main(["scene", "run", "free_vibration", "--out", out])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert out in err and "Traceback" not in err


def test_output_folder_created_before_the_run(tmp_path, monkeypatch, capsys):
    from tibpm.cli.main import main

    seen = {}

    def fake_run(scene, out_dir, progress=True, **hooks):
        seen["exists"] = (tmp_path / "new" / "deeper").is_dir()
        raise KeyboardInterrupt

    _replace_run(monkeypatch, "free_vibration", fake_run)
    rc = main(["scene", "run", "free_vibration", "--out", str(tmp_path / "new" / "deeper")])
    assert seen["exists"] and rc == 130
    assert "interrupted" in capsys.readouterr().err


def _tiny_dataset():
    import xarray as xr

    return xr.Dataset({"a": ("x", np.arange(3.0))}, attrs={"status": "complete"})


def test_failed_write_goes_to_a_fallback_file(tmp_path, capsys, monkeypatch):
    import xarray as xr

    from tibpm.io import record

    real = record._write_atomic

    def flaky(ds, path):
        if path.parent == tmp_path:
            raise OSError(28, "No space left on device")
        return real(ds, path)

    monkeypatch.setattr(record, "_write_atomic", flaky)
    path = record.write_record(_tiny_dataset(), tmp_path / "r.nc")
    err = capsys.readouterr().err
    assert path.parent != tmp_path and path.exists()
    assert str(path) in err and "r.nc" in err
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds.a.values, [0.0, 1.0, 2.0])
    path.unlink()


def test_kept_record_on_ctrl_c_is_partial_and_named(tmp_path):
    import xarray as xr

    from tibpm.io.record import KeptRecord

    def build(status):
        ds = _tiny_dataset()
        ds.attrs.update(status=status, partial=int(status != "complete"))
        return ds

    with pytest.raises(KeyboardInterrupt) as err:
        with KeptRecord(tmp_path / "k.nc", build):
            raise KeyboardInterrupt
    assert err.value.record_path == tmp_path / "k.nc"
    with xr.open_dataset(tmp_path / "k.nc") as ds:
        assert ds.attrs["status"].startswith("interrupted") and ds.attrs["partial"] == 1


def test_safety_factor_above_one_warned_at_describe(capsys):
    from tibpm.cli.main import main

    assert main(["scene", "describe", "oscillatory_shear", "--set",
                 "time.safety_factor=10"]) == 0
    out = capsys.readouterr().out
    assert "warning: time.safety_factor = 10 > 1" in out
    assert main(["scene", "describe", "oscillatory_shear"]) == 0
    assert "warning" not in capsys.readouterr().out


def test_beta_run_instability_keeps_the_record_and_names_the_keys(taichi, tmp_path, capsys):
    import xarray as xr

    from tibpm.cli.main import main

    out = tmp_path / "sf10"
    rc = main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(out),
               "--set", "time.safety_factor=10", "--set", 'run.beta_method="elastic"']
              + [a for s in SMALL_RHEOMETER for a in ("--set", s)])
    err = capsys.readouterr().err
    assert rc == 3, err
    path = out / "oscillatory_shear.nc"
    assert path.exists(), "the record the CLI names was not written"
    assert str(path) in err and "Traceback" not in err
    assert "time.safety_factor (now 10" in err and "run.quasi_static_ratio (now 20" in err
    with xr.open_dataset(path) as ds:
        assert ds.attrs["partial"] == 1
        assert ds.attrs["status"].startswith("unstable: in the elastic β run")
        assert "run.quasi_static_ratio (now 20" in ds.attrs["status"]
        assert "raise the mass scaling." not in ds.attrs["status"]  # the generic advice
        assert math.isnan(float(ds.micro_macro_factor)) and ds.sizes["omega"] == 0
    # analyze says it is partial, without a traceback
    assert main(["analyze", str(path)]) == 0
    assert "PARTIAL record" in capsys.readouterr().out


def test_record_named_after_the_scene_file_and_says_its_runner(taichi, tmp_path, capsys):
    import xarray as xr

    from tibpm.cli.main import main

    scene = tmp_path / "my_vibration.toml"
    scene.write_text('scene = "free_vibration"\n[run]\nduration = 0.0005\nsamples = 10\n')
    rc = main(["scene", "run", str(scene), "--quiet", "--out", str(tmp_path / "o")])
    assert rc == 0, capsys.readouterr().err
    assert not (tmp_path / "o" / "free_vibration.nc").exists()
    with xr.open_dataset(tmp_path / "o" / "my_vibration.nc") as ds:
        assert ds.attrs["scene_name"] == "my_vibration"
        assert ds.attrs["scene_runner"] == "free_vibration"
        assert ds.attrs["status"] == "complete" and ds.attrs["partial"] == 0


def test_scene_toml_in_a_record_reads_back_and_reruns_to_the_same_numbers(taichi, tmp_path,
                                                                         capsys):
    import xarray as xr

    from tibpm.cli.main import main

    first = tmp_path / "first"
    sets = ["--set", "run.duration=0.001", "--set", "run.samples=20", "--set",
            "run.stretch=0.02"]
    assert main(["scene", "run", "free_vibration", "--quiet", "--out", str(first)] + sets) == 0
    rec = first / "free_vibration.nc"
    with xr.open_dataset(rec) as ds:
        a = ds.load()
    doc = tomllib.loads(a.attrs["scene_toml"])          # valid TOML, newlines escaped
    assert doc["scene"] == "free_vibration" and doc["run"]["stretch"] == 0.02
    json.loads(a.attrs["law_parameters"])               # strict JSON
    again = tmp_path / "again"
    assert main(["scene", "run", "--from-record", str(rec), "--quiet", "--out",
                 str(again)]) == 0, capsys.readouterr().err
    with xr.open_dataset(again / "free_vibration.nc") as ds:
        b = ds.load()
    assert a.sizes["time"] == b.sizes["time"] > 10
    np.testing.assert_array_equal(a.kinetic_energy.values, b.kinetic_energy.values)
    np.testing.assert_array_equal(a.mean_bond_strain.values, b.mean_bond_strain.values)
    assert b.attrs["scene_toml"] == a.attrs["scene_toml"]
    # rerun into the record's own folder: the original is kept, the rerun named apart
    assert main(["scene", "run", "--from-record", str(rec), "--quiet", "--out",
                 str(first)]) == 0
    assert (first / "free_vibration_rerun.nc").exists()
    with xr.open_dataset(rec) as ds:
        np.testing.assert_array_equal(ds.kinetic_energy.values, a.kinetic_energy.values)


def test_multiline_description_and_inf_survive_the_record_text():
    from tibpm.scenes.loader import load_scene

    sc = load_scene("size_convergence")              # multi-line description, mu_m = inf
    doc = tomllib.loads(sc.to_toml())
    assert doc["description"] == sc.description and "\n" in doc["description"]
    assert doc["law"]["mu_m"] == math.inf


def test_law_parameters_attribute_is_strict_json_and_reads_back():
    import xarray as xr

    from tibpm.analysis.record_summary import law_parameters
    from tibpm.io.record import provenance
    from tibpm.scenes.loader import load_scene

    sc = load_scene("size_convergence")
    attrs = provenance(sc)
    text = attrs["law_parameters"]
    assert "Infinity" not in text
    json.loads(text, parse_constant=lambda c: pytest.fail(f"not JSON: {c}"))
    params = law_parameters(xr.Dataset(attrs=attrs))
    assert params["mu_m"] == math.inf and params["k_m"] == 13600.0


def test_record_builder_keeps_each_declaration_and_the_provenance(tmp_path):
    """A variable declared once in the builder reads back with its dims, units and long_name
    (and extra attributes), in the order added; the global attributes are provenance's with
    the status and the runner's extras; label coordinates have units "1"."""
    import xarray as xr

    from tibpm.io.record import RecordBuilder, write_record
    from tibpm.scenes.loader import load_scene

    sc = load_scene("free_vibration")
    record = RecordBuilder(sc)
    record.add("energy", "time", [1.0, 2.0], "J", "energy", note="n")
    record.add_scalars({"peak": (2.0, "J", "largest energy")})
    record.add_coord("time", [0.0, 0.5], "s", "time")
    record.add_labels("axis", ["x", "y", "z"], "axis")
    path = write_record(record.dataset("failed: planted", 1.5, particles=2), tmp_path / "b.nc")
    with xr.open_dataset(path) as ds:
        assert list(ds.data_vars) == ["energy", "peak"]
        assert ds.energy.dims == ("time",) and ds.peak.dims == ()
        assert ds.energy.attrs == {"units": "J", "long_name": "energy", "note": "n"}
        assert ds.time.attrs == {"units": "s", "long_name": "time"}
        assert ds.axis.attrs["units"] == "1" and list(ds.axis.values) == ["x", "y", "z"]
        assert ds.attrs["status"] == "failed: planted" and ds.attrs["partial"] == 1
        assert ds.attrs["wall_time_s"] == 1.5 and ds.attrs["particles"] == 2
        assert ds.attrs["scene_runner"] == "free_vibration"


def test_f32_is_refused_not_recorded_falsely():
    from tibpm.runtime import init_taichi

    with pytest.raises(ValueError, match="f32 is refused"):
        init_taichi(precision="f32")


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"), reason="about 20-30 s (four kernel "
                    "compiles): set TIBPM_SLOW=1")
def test_a_rheometer_record_reruns_to_the_same_numbers(taichi, tmp_path, capsys):
    import xarray as xr

    from tibpm.cli.main import main

    sets = [a for s in SMALL_RHEOMETER for a in ("--set", s)]
    assert main(["scene", "run", "oscillatory_shear", "--quiet", "--out",
                 str(tmp_path / "a")] + sets) == 0
    assert main(["scene", "run", "--from-record", str(tmp_path / "a" / "oscillatory_shear.nc"),
                 "--quiet", "--out", str(tmp_path / "b")]) == 0, capsys.readouterr().err
    a = xr.load_dataset(tmp_path / "a" / "oscillatory_shear.nc")
    b = xr.load_dataset(tmp_path / "b" / "oscillatory_shear.nc")
    assert float(a.micro_macro_factor) == float(b.micro_macro_factor)
    np.testing.assert_array_equal(a.stress.values, b.stress.values)
    np.testing.assert_array_equal(a.storage_modulus.values, b.storage_modulus.values)


def test_cli_says_where_a_record_went_when_its_folder_failed(taichi, tmp_path, capsys,
                                                             monkeypatch):
    import xarray as xr

    from tibpm.io import record
    from tibpm.cli.main import main

    real = record._write_atomic
    out = tmp_path / "o"

    def full_disk(ds, path):
        if path.parent == out:
            raise OSError(28, "No space left on device")
        return real(ds, path)

    monkeypatch.setattr(record, "_write_atomic", full_disk)
    rc = main(["scene", "run", "free_vibration", "--quiet", "--out", str(out), "--set",
               "run.duration=0.0005"])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err
    spare = err.strip().split("it is in ")[-1]
    with xr.open_dataset(spare) as ds:
        assert ds.attrs["status"] == "complete" and ds.sizes["time"] > 2
    record.Path(spare).unlink()
