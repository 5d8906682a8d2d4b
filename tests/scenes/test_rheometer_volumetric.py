"""The rheometer with the nodal-volume term: material 1's G*(ω) in shear is the same
within 0.5 % (measured: 2e-5) with K = 1e8 Pa added, at 0.6 and 632 rad/s. That K is ν = 0.49 at
the law's glassy modulus k_g = k_e + Σk = 4.008e6 Pa on the cubic lattice (ν = K/(k_g + 2K) =
0.4902 along a box axis; isotropic with G = k_g/2, (3K' − 2G)/(2(3K' + G)) = 0.4902 with
K' = K + k_g/3), and more at every lower frequency, where |G*| is smaller; the stable step
shrinks with the term. In compression (uniaxial strain) the term's share is elastic as set: E′
up by exactly K, E″ unchanged. A target ν is refused by name (the slab is no bulk sample)."""

import pytest
import xarray as xr

from tibpm.scenes.loader import SceneError, load_scene
from tibpm.scenes import oscillatory_shear

OMEGA = ["run.omega=[0.6, 632.0]"]


def _run(tmp_path, overrides):
    scene = load_scene("oscillatory_shear", OMEGA + overrides)
    path = oscillatory_shear.run(scene, tmp_path, progress=False, echo=lambda *a: None)
    with xr.open_dataset(path) as ds:
        return ds.load()


def test_shear_moduli_unchanged_by_the_bulk_term(taichi, tmp_path):
    plain = _run(tmp_path / "plain", [])
    stiff = _run(tmp_path / "stiff", ["volumetric.bulk_modulus=1.0e8"])
    for name in ("storage_modulus", "loss_modulus"):
        a, b = plain[name].values, stiff[name].values
        assert abs(b / a - 1).max() < 5e-5, (name, a, b)   # measured 1.0e-5
    assert (stiff.time_step.values < plain.time_step.values).all()


def test_compression_bulk_response_is_elastic_as_set(taichi, tmp_path):
    """Compression (uniaxial strain between the plates): the term adds exactly K to E′ and
    nothing to E″ (to 1e-6 of K; measured 1e-8), β (the bonds' own, measured without the term)
    unchanged."""
    small = ["run.omega=[632.0]", "run.mode=compression", "packing.cells=[3,3,4]"]
    k_term = 1.0e8
    plain = _run(tmp_path / "plain", small)
    stiff = _run(tmp_path / "stiff", small + [f"volumetric.bulk_modulus={k_term}"])
    assert float(stiff.micro_macro_factor) == float(plain.micro_macro_factor)
    added = stiff.storage_modulus.values - plain.storage_modulus.values
    assert abs(added / k_term - 1).max() < 1e-8, added   # measured 1.5e-9
    lost = stiff.loss_modulus.values - plain.loss_modulus.values
    assert abs(lost / k_term).max() < 1e-7, lost   # measured 1.1e-8


def test_what_the_rheometer_refuses():
    with pytest.raises(SceneError, match="volumetric"):
        load_scene("oscillatory_shear", ["volumetric.poisson_ratio=0.49"])
