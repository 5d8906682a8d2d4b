"""Scene file squeeze_flow_material1, small: a 4³ cube of material 1 (material moduli, the
nodal-volume term at ν = 0.49 against |G*| at 335 rad/s) squeezed between frictionless plates to
3 % strain (about 15 s). The plate stress F H/(A₀ H₀) (A₀ the plate area the columns carry, H
the bonded height h − 2r) follows the exact 3 ∫ G(t − s) ε̇ ds, ε = v t/H₀: measured −4.4 to
−5.0 % from 0.5 % to 3 % strain at 4³ (−2.4 to −2.6 % at 8³, −1.7 to −1.9 % at 12³: the
lattice's free faces, shrinking as 1/n, and ν < ½; results/flow_material1.md).

Planted faults, each seen to fail here: the volume term's K a tenth; the slowest arm dropped
from the linear prediction."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from tibpm.mechanics import squeeze_theory as sq
from tibpm.scenes import RUNNERS
from tibpm.scenes.build import make_packing, scene_bond_law
from tibpm.scenes.loader import load_scene
from tibpm.scenes.squeeze_flow import material_moduli

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "squeeze_flow_material1.toml"
SMALL = ["packing.cells=[4, 4, 4]", "packing.radius=0.9375e-3", "run.final_gap_ratio=0.97",
         "run.retessellate_strain=0", "run.samples=30"]


@pytest.fixture(scope="module")
def squeeze(taichi, tmp_path_factory):
    scene = load_scene(str(SCENE), SMALL)
    path = RUNNERS[scene.runner].run(scene, tmp_path_factory.mktemp("squeeze1"), progress=False)
    with xr.open_dataset(path) as ds:
        return ds.load(), scene


def test_a_poisson_ratio_replaces_the_packaged_bulk_modulus():
    assert "bulk_modulus" not in load_scene(str(SCENE))["volumetric"]
    given = load_scene(str(SCENE), ["volumetric.bulk_modulus=1e6"])["volumetric"]
    assert given["bulk_modulus"] == 1e6 and "poisson_ratio" not in given


def test_the_term_takes_its_poisson_ratio_against_the_modulus_at_the_reference_omega(squeeze):
    ds, scene = squeeze
    law = scene_bond_law(scene)
    omega = scene["run"]["volumetric_reference_omega"]
    assert omega == 335.0
    assert ds.attrs["volumetric_reference_modulus"] == pytest.approx(
        abs(complex(law.complex_modulus(omega))), rel=1e-12)


def test_small_strain_plate_stress_is_three_g_boltzmann(squeeze):
    ds, scene = squeeze
    assert ds.attrs["status"] == "complete" and ds.attrs["poisson_ratio_target"] == 0.49
    x, r, _ = make_packing(scene)
    side = (x + r[:, None]).max(axis=0) - (x - r[:, None]).min(axis=0)
    cut = 2 * float(r.mean())
    height0, height = ds.attrs["initial_gap_m"] - cut, ds.gap.values - cut
    k, mu, k_e = material_moduli(scene)
    t, v = ds.time.values, ds.attrs["plate_speed_m_s"]
    strain = v * t / height0
    window = strain >= 0.005 - 1e-12
    sigma = sq.plate_stress(ds.plate_force.values, side[0] * side[1] * height0, height)
    rel = sigma[window] / sq.linear_stress(k, mu, k_e, height0, v, t[window]) - 1
    assert strain[-1] == pytest.approx(0.03 * 7.5 / (7.5 - cut * 1e3), rel=1e-12)
    # measured −4.4 … −5.0 %: the bound leaves about a point either way
    assert np.all((rel > -0.06) & (rel < -0.034)), rel
