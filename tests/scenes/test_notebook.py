"""The packaged notebook ``tibpm/notebooks/moduli.ipynb`` runs on a fresh record (no jupyter:
every code cell is executed in order in one namespace, matplotlib on Agg)."""

import json
from pathlib import Path

import numpy as np
import pytest

NOTEBOOK = Path(__file__).resolve().parents[2] / "tibpm" / "notebooks" / "moduli.ipynb"


def test_notebook_is_packaged_nbformat4():
    from importlib.resources import files

    nb = json.loads(files("tibpm").joinpath("notebooks/moduli.ipynb").read_text("utf-8"))
    assert nb["nbformat"] == 4
    assert any(c["cell_type"] == "code" for c in nb["cells"])


@pytest.fixture(scope="module")
def record(taichi, tmp_path_factory):
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear as osc

    sc = load_scene("oscillatory_shear", ["packing.cells=[4, 4, 4]", "run.omega=[1.0, 10.0]"])
    return osc.run(sc, tmp_path_factory.mktemp("nb"), progress=False, echo=None)


def _run_notebook():
    """Every code cell in order in one namespace, as a kernel would; the namespace."""
    nb = json.loads(NOTEBOOK.read_text("utf-8"))
    namespace = {"__name__": "__main__"}
    for n, cell in enumerate(c for c in nb["cells"] if c["cell_type"] == "code"):
        src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
        exec(compile(src, f"moduli.ipynb[code cell {n}]", "exec"), namespace)
    return namespace


def test_notebook_finds_the_main_jobs_record_from_its_own_folder(record, tmp_path,
                                                                 monkeypatch, capsys):
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.delenv("TIBPM_RECORD", raising=False)
    (tmp_path / "out").mkdir()
    shutil.copyfile(record, tmp_path / "out" / "oscillatory_shear.nc")  # the main job's place
    folder = tmp_path / "tibpm" / "notebooks"
    folder.mkdir(parents=True)
    monkeypatch.chdir(folder)           # jupyter nbconvert --execute runs it in its folder
    namespace = _run_notebook()
    assert Path(namespace["record"]) == tmp_path / "out" / "oscillatory_shear.nc"
    assert "largest error" in capsys.readouterr().out
    plt.close("all")


def test_notebook_runs_on_a_record(record, tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = record
    capsys.readouterr()
    monkeypatch.setenv("TIBPM_RECORD", str(path))
    monkeypatch.chdir(tmp_path)          # the default path must not be what is read
    plt.close("all")

    namespace = _run_notebook()
    out = capsys.readouterr().out

    ds = namespace["ds"]
    beta = float(ds.micro_macro_factor)
    assert "micro-macro factor" in out and "error [%]" in out
    for n in range(2):   # both frequencies' G′/β and G″/β as the table prints them
        assert f"{float(ds.storage_modulus[n]) / beta:14.6g}".strip() in out
        assert f"{float(ds.loss_modulus[n]) / beta:14.6g}".strip() in out
    assert "largest error" in out

    figs = [plt.figure(i) for i in plt.get_fignums()]
    assert len(figs) == 1
    ax = figs[0].axes[0]
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
    lines = ax.get_lines()
    assert len(lines) == 4          # G′, G″ law curves and G′, G″ simulated / β points
    sim = [ln for ln in lines if ln.get_marker() in ("o", "s")]
    np.testing.assert_allclose(sorted(sim[0].get_xdata()), [1.0, 10.0])
    np.testing.assert_allclose(sim[0].get_ydata(), ds.storage_modulus.values / beta)
    png = tmp_path / "nb.png"
    figs[0].savefig(png)
    assert png.stat().st_size > 5000
    plt.close("all")
