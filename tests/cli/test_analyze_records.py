"""``tibpm analyze`` on a small record of every runner and on a two-key sweep record: the status
first, a summary of the measured values beside the exact ones, a PNG, exit 0."""

from pathlib import Path

import numpy as np
import pytest

#: one small run of each runner (the README's short runs)
SMALL_RUNS = {
    "oscillatory_shear": ["oscillatory_shear", "run.omega=[10.0]", "run.periods=1.5",
                          "run.skip_periods=0.5", "packing.cells=[3, 3, 3]"],
    "periodic_cell": ["periodic_cell", "packing.cells=[3,3,3]"],
    "periodic_cell_material1": ["scenes/periodic_cell_material1.toml", "packing.cells=[3,3,3]",
                                "run.omega=[19.4734]"],
    "size_convergence": ["size_convergence", "run.particles=[172]", "run.diameters=[0.946e-3]",
                         "run.periods=1.5", "run.skip_periods=0.5"],
    "free_vibration": ["free_vibration"],
    "extrusion": ["extrusion", "run.hold_time=0.1", "packing.cells=[4,4,5]", "run.samples=20",
                  "run.snapshots=2"],
    "gravity_flow": ["gravity_flow", "run.duration=0.05", "run.samples=20", "run.snapshots=2"],
}

#: what each runner's summary puts beside what (a line that must be there)
SUMMARY_LINES = {
    "oscillatory_shear": "G′sim/β [Pa]",
    "periodic_cell": "shear factor [1]",
    "periodic_cell_material1": "G′pred [Pa]",
    "size_convergence": "Richardson limit",
    "free_vibration": "mean bond strain",
    "extrusion": "compression viscosity [Pa s]",
    "gravity_flow": "flow rate [1/s]",
}


def _run(scene_and_sets, out):
    from tibpm.cli.main import main

    scene, *sets = scene_and_sets
    argv = ["scene", "run", scene, "--out", str(out), "--quiet"]
    argv += [a for s in sets for a in ("--set", s)]
    assert main(argv) == 0
    return out / f"{Path(scene).stem}.nc"


class _Records(dict):
    """The small records, each run when first asked for."""

    def __init__(self, out):
        super().__init__()
        self.out = out

    def __missing__(self, name):
        self[name] = _run(SMALL_RUNS[name], self.out)
        return self[name]


@pytest.fixture(scope="module")
def records(taichi, tmp_path_factory):
    return _Records(tmp_path_factory.mktemp("records"))


def _analyze(path, capsys, tmp_path):
    from tibpm.cli.main import main

    png = tmp_path / f"{path.stem}.png"
    rc = main(["analyze", str(path), "--plot", str(png)])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err, png


@pytest.mark.parametrize("name", sorted(SMALL_RUNS))
def test_analyze_reads_every_runners_record(records, name, capsys, tmp_path):
    rc, out, err, png = _analyze(records[name], capsys, tmp_path)
    assert rc == 0, err
    assert out.splitlines()[0].startswith("record of scene ") and "complete" in out, out
    assert SUMMARY_LINES[name] in out, out
    assert png.is_file() and png.stat().st_size > 1000, out
    assert "Traceback" not in err


def test_scene_run_ends_with_the_summary_analyze_prints(records, capsys, tmp_path):
    _run(SMALL_RUNS["free_vibration"], tmp_path)
    run_out = capsys.readouterr().out
    rc, out, _, _ = _analyze(tmp_path / "free_vibration.nc", capsys, tmp_path)
    assert rc == 0 and out.split("plot written")[0].strip() in run_out


def _two_key_sweep(records, tmp_path):
    """The joined record of ``--over run.omega=1,10 --over bonds.alpha=1.0,0.5``, joined by the
    sweep's own code from task records made of one small rheometer record."""
    import xarray as xr

    from tibpm.study.scene_sweep import join_records, plan_sweep

    base = xr.open_dataset(records["oscillatory_shear"]).load()
    _, axes, tasks = plan_sweep("oscillatory_shear", SMALL_RUNS["oscillatory_shear"][1:],
                                ["run.omega=1,10", "bonds.alpha=1.0,0.5"])
    paths = {}
    for t in tasks:
        ds = base.assign_coords(omega=[float(t.coords["omega"])])
        ds["micro_macro_factor"] = ds.micro_macro_factor * t.coords["bonds_alpha"]
        paths[t.name] = tmp_path / f"{t.name}.nc"
        ds.to_netcdf(paths[t.name])
    joined = join_records(axes, tasks, paths)
    joined.attrs.update(status="complete", sweep_dimensions='{"omega": "run.omega", '
                                                          '"bonds_alpha": "bonds.alpha"}')
    joined.to_netcdf(tmp_path / "oscillatory_shear_sweep.nc")
    return tmp_path / "oscillatory_shear_sweep.nc", base


def test_analyze_reads_a_two_key_sweep_record_like_a_scenes(records, capsys, tmp_path):
    path, base = _two_key_sweep(records, tmp_path)
    rc, out, err, png = _analyze(path, capsys, tmp_path)
    assert rc == 0 and "Traceback" not in err, err
    assert out.splitlines()[0] == ("record of scene oscillatory_shear (runner "
                                   "oscillatory_shear): complete")
    beta = float(base.micro_macro_factor)
    for alpha in (1.0, 0.5):
        block = out.split(f"-- bonds.alpha = {alpha:g}\n")[1].split("--")[0]
        assert f"β = {beta * alpha:.6g}" in block
        rows = [ln.split() for ln in block.splitlines() if ln.strip()[:1].isdigit()]
        assert [float(r[0]) for r in rows] == [1.0, 10.0]
        np.testing.assert_allclose(float(rows[0][1]),
                                   float(base.storage_modulus[0]) / beta / alpha, rtol=1e-5)
    assert png.is_file()
