"""Test-suite set-up: Taichi is started once per session, on the CPU in f64, through the one
function that owns ``ti.init``. Tests that need Taichi take the ``taichi`` fixture."""

import pytest


@pytest.fixture(scope="session")
def taichi():
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    import taichi as ti

    return ti
