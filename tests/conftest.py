"""Test-suite set-up: Taichi is started once per session, on the CPU in f64, through the one
function that owns ``ti.init``. Tests that need Taichi take the ``taichi`` fixture."""

import os
from pathlib import Path

import pytest

#: Taichi's offline cache of the test suite, apart from the user's (~/.cache/taichi): the suite
#: compiles some thousands of kernel variants, more than Taichi's default cache size (100 MB,
#: least recently used evicted), so sharing the user's cache would evict the kernels of the
#: user's own scenes and sweeps and make their next runs compile again. Set
#: TI_OFFLINE_CACHE_FILE_PATH to choose another place.
TEST_KERNEL_CACHE = Path.home() / ".cache" / "tibpm" / "test-ticache"
TEST_KERNEL_CACHE_BYTES = 1 << 30


def pytest_configure(config):
    os.environ.setdefault("TI_OFFLINE_CACHE_FILE_PATH", str(TEST_KERNEL_CACHE))
    os.environ.setdefault("TI_OFFLINE_CACHE_MAX_SIZE_OF_FILES", str(TEST_KERNEL_CACHE_BYTES))


@pytest.fixture(scope="session")
def taichi():
    from tibpm.runtime import init_taichi

    init_taichi(arch="cpu", precision="f64")
    import taichi as ti

    return ti


@pytest.fixture(scope="module", autouse=True)
def fresh_taichi_per_module():
    """Each test module starts with Taichi's fields freed (``ti.init`` again with the same
    settings): a process that builds a hundred simulations runs out of Taichi's field memory
    and crashes in ``from_numpy``."""
    from tibpm.runtime import restart_taichi

    restart_taichi()
    yield


# ----------------------------------------------------------------------------- progress
# Taichi compiles each kernel on first use (5-60 s each; about 5 min for the suite with an empty
# cache). So that a long compile is not mistaken for a hang, a test still running after
# PROGRESS_EVERY_S seconds says so on the terminal, and again every PROGRESS_EVERY_S seconds.
PROGRESS_EVERY_S = 20.0


def _say(config, line: str):
    """Write a line on the terminal past pytest's output capture (its saved stdout), else to
    sys.stdout (under -s)."""
    import os
    import sys

    capman = config.pluginmanager.get_plugin("capturemanager")
    fd = getattr(getattr(getattr(capman, "_global_capturing", None), "out", None),
                 "targetfd_save", None)
    if isinstance(fd, int):
        os.write(fd, (line + "\n").encode())
    else:
        sys.stdout.write(line + "\n")
        sys.stdout.flush()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    import threading
    import time

    done = threading.Event()
    start = time.perf_counter()

    def tell():
        while not done.wait(PROGRESS_EVERY_S):
            _say(item.config, f"\n  ... {item.nodeid} still running after "
                              f"{time.perf_counter() - start:.0f} s (Taichi compiling kernels "
                              "on first use, or a long run)")

    thread = threading.Thread(target=tell, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()
        thread.join()
