"""Every packaged notebook (``tibpm/notebooks/*.ipynb``) runs in a Jupyter kernel (nbclient) on a
small record of its kind that this module makes with the ``tibpm`` command, and without one
prints the command that makes it, with no traceback. The notebooks are shipped, stripped of
outputs, and listed in docs/records.md."""

import json
import os
import shutil
import subprocess
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import nbclient   # the test extra installs them (pyproject), as the notebook extra does
import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ROOT / "tibpm" / "notebooks"
DATA = ROOT / "tests" / "data" / "rheometer" / "semicolon_decimal_comma.csv"
SHORT_RHEOMETER = ["--set", "run.periods=1.5", "--set", "run.skip_periods=0.5",
                   "--set", "packing.cells=[4,4,4]"]

#: notebook → (the record it reads, as the README's command writes it; the `tibpm` arguments
#: this module makes it with, short runs, in a folder whose out/ holds it)
RECORDS = {
    "moduli": ("out/oscillatory_shear.nc",
               ["scene", "run", "oscillatory_shear", "--set", "run.omega=[1.0, 10.0]",
                *SHORT_RHEOMETER, "--out", "out", "--quiet"]),
    "extrusion": ("out/extrusion.nc",
                  ["scene", "run", "extrusion", "--set", "run.hold_time=0.1",
                   "--set", "packing.cells=[4,4,5]", "--set", "run.samples=20",
                   "--set", "run.snapshots=2", "--out", "out", "--quiet"]),
    "gravity_flow": ("out/gravity_flow.nc",
                     ["scene", "run", "gravity_flow", "--set", "run.duration=0.05",
                      "--set", "run.samples=20", "--set", "run.snapshots=2", "--out", "out",
                      "--quiet"]),
    "periodic_cell": ("out/periodic_cell.nc",
                      ["scene", "run", "periodic_cell", "--set", "packing.cells=[3,3,3]",
                       "--out", "out", "--quiet"]),
    "sweep": ("out/oscillatory_shear_sweep.nc",
              ["sweep", "oscillatory_shear", "--over", "run.omega=10,100",
               "--over", "bonds.alpha=1.0,0.5", *SHORT_RHEOMETER, "--workers", "1",
               "--out", "out", "--quiet"]),
    "calibration": ("params.toml",
                    ["calibrate", DATA.name, "--law", "maxwell", "--arms", "auto",
                     "--beta", "0.5", "--out", "params.toml"]),
}
#: a second record of a notebook that reads two kinds (the periodic cell's oscillatory mode)
OSCILLATORY_CELL = ["scene", "run", "periodic_cell", "--set", "packing.cells=[3,3,3]",
                    "--set", "run.mode=oscillatory", "--set", "run.omega=[1.0, 100.0]",
                    "--out", "osc", "--quiet"]
#: the sweep notebook's seed ensemble: two random packings (a small slab), two frequencies
SEED_SWEEP = ["sweep", "oscillatory_shear", "--over", "run.omega=10,100", "--seeds", "2",
              "--set", "packing.kind=random", "--set", "packing.box=[3e-3,3e-3,4e-3]",
              "--set", "packing.solid_fraction=0.5", "--set", "run.periods=1.5",
              "--set", "run.skip_periods=0.5", "--workers", "1", "--out", "seeds", "--quiet"]


def _tibpm(args, cwd):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT),
                                                                     os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([sys.executable, "-m", "tibpm.cli.main", *args], cwd=cwd, env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"tibpm {' '.join(args)}:\n{run.stdout}\n{run.stderr}"


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """notebook → the folder holding its record (each where the README's command writes it);
    the oscillatory periodic cell's record under ``"periodic_cell_oscillatory"``, the seed
    ensemble's under ``"sweep_seeds"``."""
    base = tmp_path_factory.mktemp("records")
    jobs = {name: (base / name, args) for name, (_, args) in RECORDS.items()}
    jobs["periodic_cell_oscillatory"] = (base / "periodic_cell_oscillatory", OSCILLATORY_CELL)
    jobs["sweep_seeds"] = (base / "sweep_seeds", SEED_SWEEP)
    for folder, _ in jobs.values():
        folder.mkdir()
    shutil.copyfile(DATA, base / "calibration" / DATA.name)   # named relative to params.toml
    # the sweep's worker beside the scenes in turn: two processes for the two cores
    sweeps = [jobs[name] for name in ("sweep", "sweep_seeds")]
    rest = [job for name, job in jobs.items() if name not in ("sweep", "sweep_seeds")]
    with ThreadPoolExecutor(2) as pool:
        sweep = pool.submit(lambda: [_tibpm(args, folder) for folder, args in sweeps])
        scenes = pool.submit(lambda: [_tibpm(args, folder) for folder, args in rest])
        sweep.result()
        scenes.result()
    return {name: folder for name, (folder, _) in jobs.items()}


def execute(name, kernel, cwd, record=None):
    """Run notebook ``name`` in ``kernel``, its namespace cleared, in the working directory
    ``cwd`` (jupyter runs a notebook in its own folder), ``TIBPM_RECORD`` set to ``record`` or
    unset; its printed text and the number of images it shows. An error in any cell raises
    CellExecutionError."""
    return run_cells(nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4), kernel, cwd,
                     record)


def run_cells(nb, kernel, cwd, record=None):
    setup = ['get_ipython().run_line_magic("reset", "-f")', "import os as _os",
             f"_os.chdir({str(cwd)!r})", '_os.environ.pop("TIBPM_RECORD", None)']
    if record is not None:
        setup.append(f"_os.environ['TIBPM_RECORD'] = {str(record)!r}")
    nb.cells.insert(0, nbformat.v4.new_code_cell("\n".join(setup + ["del _os"])))
    client = nbclient.NotebookClient(nb, km=kernel, timeout=120)
    try:
        client.execute()
    finally:
        if client.kc is not None:
            client.kc.stop_channels()
    text, images = [], 0
    for cell in nb.cells[1:]:
        for out in cell.get("outputs", []):
            if out["output_type"] == "stream":
                text.append(out["text"])
            elif out["output_type"] in ("display_data", "execute_result"):
                text.append(out["data"].get("text/plain", ""))
                images += "image/png" in out["data"]
    return "".join(text), images


@pytest.fixture(scope="module")
def kernel():
    """One Jupyter kernel for the module's notebooks (a kernel starts in seconds; each notebook
    clears its namespace first), seeing this checkout's tibpm."""
    from jupyter_client import KernelManager

    env = {k: v for k, v in os.environ.items() if k != "TIBPM_RECORD"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    env["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
    km = KernelManager(kernel_name="python3")
    km.start_kernel(env=env)
    yield km
    km.shutdown_kernel(now=True)


def _command(name):
    """The command a notebook's first code cell names (``COMMAND = "tibpm ..."``)."""
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    code = next(c.source for c in nb.cells if c.cell_type == "code")
    return code.split('COMMAND = "')[1].split('"')[0]


def _notebook_folder(root):
    folder = root / "tibpm" / "notebooks"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


# --------------------------------------------------------------------------- the shipped files
def test_every_notebook_is_shipped_stripped_and_listed():
    """The notebooks are nbformat 4, have no outputs in git, are in pyproject's package-data and
    in docs/records.md's table with the command that writes their record."""
    found = sorted(p.stem for p in NOTEBOOKS.glob("*.ipynb"))
    assert found == sorted(RECORDS)
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))
    assert "notebooks/*.ipynb" in pyproject["tool"]["setuptools"]["package-data"]["tibpm"]
    extras = pyproject["project"]["optional-dependencies"]
    for package in ("nbclient", "ipykernel"):
        assert any(d.startswith(package) for d in extras["notebook"])
        assert any(d.startswith(package) for d in extras["test"])
    docs = (ROOT / "docs" / "records.md").read_text("utf-8")
    for name in found:
        nb = json.loads((NOTEBOOKS / f"{name}.ipynb").read_text("utf-8"))
        assert nb["nbformat"] == 4
        code = [c for c in nb["cells"] if c["cell_type"] == "code"]
        assert code and all(not c["outputs"] and c["execution_count"] is None for c in code)
        first = "".join(nb["cells"][0]["source"])
        assert "tibpm " in first and RECORDS[name][0] in first, name
        row = next(line for line in docs.splitlines()
                   if line.startswith(f"| `tibpm/notebooks/{name}.ipynb`"))
        assert f"`{_command(name)}`" in row and f"`{RECORDS[name][0]}`" in row, name
        assert "import taichi" not in json.dumps(nb)


# --------------------------------------------------------------------------- missing records
@pytest.mark.parametrize("name", sorted(RECORDS))
def test_without_a_record_the_notebook_prints_the_command_that_makes_it(name, kernel, tmp_path):
    """Planted: a notebook whose later cell reads the record unguarded fails here."""
    text, images = execute(name, kernel, _notebook_folder(tmp_path))
    command = _command(name)
    assert command.startswith("tibpm ") and f"`{command}`" in text
    assert RECORDS[name][0] in text and "Traceback" not in text and images == 0


def test_a_missing_tibpm_record_file_is_named(kernel, tmp_path):
    text, _ = execute("extrusion", kernel, tmp_path, record=tmp_path / "gone.nc")
    assert "gone.nc" in text and "tibpm scene run extrusion" in text


def test_an_error_in_any_cell_fails_the_run(kernel, tmp_path):
    """The check that every test here relies on: an error planted in a notebook's last cell
    raises (nbclient stops there and reports it)."""
    nb = nbformat.read(NOTEBOOKS / "moduli.ipynb", as_version=4)
    nb.cells[-1].source += "\nraise RuntimeError('planted')"
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="planted"):
        run_cells(nb, kernel, tmp_path)


# --------------------------------------------------------------------------- on records
def test_moduli_notebook_finds_the_main_job_from_its_own_folder(records, kernel):
    """The README's main job writes out/oscillatory_shear.nc in the checkout; the notebook,
    run in tibpm/notebooks/, finds it there and prints its table and one log–log figure."""
    import xarray as xr

    text, images = execute("moduli", kernel, _notebook_folder(records["moduli"]))
    ds = xr.open_dataset(records["moduli"] / "out" / "oscillatory_shear.nc")
    beta = float(ds.micro_macro_factor)
    assert str(records["moduli"] / "out" / "oscillatory_shear.nc") in text
    for n in range(2):   # both frequencies' G′/β and G″/β as the table prints them
        assert f"{float(ds.storage_modulus[n]) / beta:14.6g}".strip() in text
        assert f"{float(ds.loss_modulus[n]) / beta:14.6g}".strip() in text
    assert "largest error" in text and images == 1
    for n in range(2):   # each frequency's error against its run's wall time
        assert (f"ω = {float(ds.omega[n]):.4g} rad/s: error "
                f"{float(ds.relative_error[n]) * 100:.3g} % in {float(ds.wall_time[n]):.3g} s"
                in text), text


def test_extrusion_notebook(records, kernel):
    import xarray as xr

    record = records["extrusion"] / "out" / "extrusion.nc"
    text, images = execute("extrusion", kernel, records["extrusion"], record=record)
    ds = xr.open_dataset(record)
    assert "largest |σ − σ_predicted|" in text
    for v in ("compression_viscosity", "compression_viscosity_exact",
              "heuristic_compression_viscosity", "relaxation_viscosity"):
        assert f"{float(ds[v]):.6g}" in text, v
    assert "2 snapshots" in text or "3 snapshots" in text
    assert images == 3          # stress against time, the viscosities, the snapshots


def test_gravity_flow_notebook(records, kernel):
    import xarray as xr

    text, images = execute("gravity_flow", kernel, _notebook_folder(records["gravity_flow"]))
    ds = xr.open_dataset(records["gravity_flow"] / "out" / "gravity_flow.nc")
    for v in ("flow_rate", "viscosity_axial", "viscosity_axial_exact", "heuristic_viscosity"):
        assert f"{float(ds[v]):.6g}" in text, v
    assert "2 snapshots" in text and images == 2


def test_periodic_cell_notebook_in_both_modes(records, kernel):
    import xarray as xr

    static = records["periodic_cell"] / "out" / "periodic_cell.nc"
    text, images = execute("periodic_cell", kernel, records["periodic_cell"], record=static)
    ds = xr.open_dataset(static)
    for v in ("shear_factor", "shear_factor_oracle", "bulk_factor", "poisson_ratio_oracle"):
        assert f"{float(ds[v]):.6g}" in text, v
    assert "static mode: no G*" in text and images == 1

    oscillatory = records["periodic_cell_oscillatory"] / "osc" / "periodic_cell.nc"
    text, images = execute("periodic_cell", kernel, records["periodic_cell"], record=oscillatory)
    ds = xr.open_dataset(oscillatory)
    assert f"{float(ds.relative_error.max()) * 100:.4f} %" in text
    assert "not measured in oscillatory mode" in text and images == 1


def test_sweep_notebook_plots_against_every_swept_key(records, kernel):
    import xarray as xr

    text, images = execute("sweep", kernel, _notebook_folder(records["sweep"]))
    ds = xr.open_dataset(records["sweep"] / "out" / "oscillatory_shear_sweep.nc")
    assert set(json.loads(ds.attrs["sweep_dimensions"])) == {"omega", "bonds_alpha"}
    assert "bonds_alpha" in text and images == 1
    assert f"{float(ds.relative_error.max()) * 100:.4f} %" in text


def test_sweep_notebook_draws_a_seed_ensemble_with_its_interval(records, kernel):
    """The mean of G′/β over the seeds and the half-width of its 95 % interval at each
    frequency, as the notebook prints them beside its band (planted: the notebook without
    the interval fails here)."""
    import xarray as xr

    from tibpm.analysis.ensembles import mean_interval

    record = records["sweep_seeds"] / "seeds" / "oscillatory_shear_sweep.nc"
    text, images = execute("sweep", kernel, records["sweep_seeds"], record=record)
    ds = xr.open_dataset(record)
    assert ds.attrs["ensemble_dimension"] == "packing_seed" and ds.sizes["packing_seed"] == 2
    g = ds.storage_modulus / ds.micro_macro_factor
    mean, half = mean_interval(g.values, g.get_axis_num("packing_seed"))
    assert np.all(half > 0)     # two packings, two answers
    for w, m, h in zip(ds.omega.values, mean, half):
        assert f"omega = {w:.4g}: G′/β = {m:.6g} ± {h:.3g} Pa" in text, text
    assert "seed ensemble: 2 seeds along packing_seed" in text and images == 1


def test_calibration_notebook_shows_data_fit_and_residuals(records, kernel):
    text, images = execute("calibration", kernel, _notebook_folder(records["calibration"]))
    assert "semicolon_decimal_comma.csv: 12 points, 12 in the fitted range" in text
    assert "largest residual" in text and "k_e" in text and images == 1
    # the band: the same covariance as the one calibrate wrote into [meta] (η₀'s interval)
    meta = tomllib.loads((records["calibration"] / "params.toml").read_text("utf-8"))["meta"]
    low, high = meta["zero_shear_viscosity_interval_material"]
    assert "95 % band drawn" in text and f"interval {low:.6g}–{high:.6g}" in text, text
