"""Scene squeeze_flow with the material carried by the kernel stress (run.material =
"kernel_stress", the packaged default), small: 216 particles of the gravity_flow fluid
(material moduli, η₀ = 110 Pa·s) squeezed between the term's mirror planes from h₀ = 10 mm to
h/h₀ = 0.5. Measured here: F h²/(3 v V₀) within 0.21 % of the Lodge fluid of the same history
at h/h₀ = 0.9, 0.7 and 0.5 (so within 2.3 % of η₀) and the volume within 0.03 %; a run stopped
after a checkpoint resumes to the uninterrupted record; the refusals name the key.

Planted faults (benchmarks/planted_faults.py): the neighbour list never rebuilt, the bulk term
off, the mirror images left out, the convected terms of the arms dropped."""

import numpy as np
import pytest
import xarray as xr

from tibpm.scenes import RUNNERS
from tibpm.scenes.loader import SceneError, load_scene

SMALL = ["packing.cells=[6, 6, 6]", "packing.radius=0.8333333333e-3", "run.final_gap_ratio=0.5",
         "run.samples=40"]


@pytest.fixture(scope="module")
def squeeze(taichi, tmp_path_factory):
    scene = load_scene("squeeze_flow", SMALL)
    path = RUNNERS[scene.runner].run(scene, tmp_path_factory.mktemp("kernel"), progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_squeeze_follows_the_lodge_fluid(squeeze):
    """The apparent viscosity against the Lodge fluid's of the same history: measured
    −0.21 %, +0.04 %, +0.07 % at h/h₀ = 0.9, 0.7, 0.5; bound 0.6 %. η₀ itself lies 1.3–2.2 %
    above the Lodge fluid there (its elongational thinning at Wi ≤ 0.02)."""
    for tag in ("90", "70", "50"):
        measured = float(squeeze[f"apparent_viscosity_at_{tag}"])
        lodge = float(squeeze[f"apparent_viscosity_lodge_at_{tag}"])
        assert measured == pytest.approx(lodge, rel=6e-3), tag
        assert measured == pytest.approx(110.0, rel=0.05), tag


def test_volume_is_held(squeeze):
    """Σ V0_i J_i within 0.1 % of V₀ throughout (measured 0.028 %)."""
    assert float(squeeze.volume_deviation_max) < 1e-3
    assert squeeze.attrs["bonds"] == 0
    assert squeeze.attrs["initial_volume_m3"] == pytest.approx(1e-6, rel=1e-9)


@pytest.mark.parametrize("override, key", [("run.wall_friction=0.3", "wall_friction"),
                                           ("volumetric.bulk_modulus=1e6", "volumetric"),
                                           ("run.retessellate_strain=0.02",
                                            "retessellate_strain"),
                                           ('contacts.model="hertz"', "contacts"),
                                           ("renewal.stretch=0.1", "renewal")])
def test_the_bonded_networks_settings_are_refused(override, key):
    with pytest.raises(SceneError, match=key):
        load_scene("squeeze_flow", SMALL + [override])


def test_one_bulk_modulus_replaces_the_other():
    scene = load_scene("squeeze_flow", SMALL + ["kernel_stress.poisson_ratio=0.49"])
    assert scene["kernel_stress"] == {"support": 2.0, "poisson_ratio": 0.49}


def test_kernel_stress_is_refused_where_no_runner_builds_it():
    with pytest.raises(SceneError, match="kernel_stress"):
        load_scene("oscillatory_shear", ["kernel_stress.bulk_modulus=1e5"])


def test_describe_names_the_kernel_and_no_bonds():
    from tibpm.scenes.squeeze_flow import describe_terms, plan_squeeze

    scene = load_scene("squeeze_flow", SMALL)
    plan = plan_squeeze(scene)
    assert plan.system.n_bonds == 0 and plan.wall_term is None
    assert any(line.startswith("kernel_stress") for line in describe_terms(scene))


def test_stopped_and_resumed_squeeze_is_the_uninterrupted_one(taichi, tmp_path, monkeypatch,
                                                              capsys):
    """A 64-particle kernel squeeze to h/h₀ = 0.9 stopped after its first checkpoint resumes
    to the uninterrupted record (the arms' stresses, volume ratios and the neighbour list are
    Taichi fields the checkpoint walks)."""
    from test_scene_checkpoints import comparable, stop_after_write

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import SceneCheckpoints

    args = [a for s in ["packing.cells=[4,4,4]", "packing.radius=1.25e-3",
                        "run.final_gap_ratio=0.9", "run.samples=20"] for a in ("--set", s)]
    assert main(["scene", "run", "squeeze_flow", "--quiet", "--out", str(tmp_path / "whole")]
                + args) == 0
    original = stop_after_write(monkeypatch, lambda rows, sim, within: True, "stopped")
    out = tmp_path / "stopped"
    assert main(["scene", "run", "squeeze_flow", "--quiet", "--out", str(out),
                 "--checkpoint-every", "50"] + args) != 0
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    assert main(["scene", "resume", str(out / "squeeze_flow.checkpoint.npz"), "--quiet"]) == 0, \
        capsys.readouterr().err
    whole = xr.load_dataset(tmp_path / "whole" / "squeeze_flow.nc")
    resumed = xr.load_dataset(out / "squeeze_flow.nc")
    assert resumed.attrs["partial"] == 0
    xr.testing.assert_identical(comparable(whole), comparable(resumed))
