"""The one place that starts Taichi.

Every scene runner, the CLI and the test-suite fixture call :func:`init_taichi`; nothing else in
tibpm calls ``ti.init``. Calling ``ti.init`` a second time resets every field, so repeated calls
with the same settings are no-ops here, and a call with different settings is refused.
"""

from __future__ import annotations

import contextlib
import os
import sys

ARCHS = ("cpu", "cuda", "vulkan", "gpu")
PRECISIONS = ("f64",)
_state: dict = {}


def init_taichi(arch: str = "cpu", precision: str = "f64", cpu_threads: int | None = None,
                debug: bool = False) -> str:
    """Start Taichi once; return the arch name actually in use.

    arch: one of ``cpu``, ``cuda``, ``vulkan``, ``gpu`` (Taichi picks a GPU backend).
    precision: ``f64``, the only one the engine computes in (``f32`` is refused).
    """
    if arch not in ARCHS:
        raise ValueError(f"arch = {arch!r}: expected one of {', '.join(ARCHS)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision = {precision!r}: expected 'f64'" + (
            " (f32 is refused: the engine's fields and kernels are f64, so a record would "
            "claim a precision it was not computed in)" if precision == "f32" else ""))
    key = (arch, precision, cpu_threads, debug)
    if _state:
        if _state["key"] != key:
            raise RuntimeError(
                f"Taichi already started with arch={_state['key'][0]!r}, "
                f"precision={_state['key'][1]!r}; one process runs one Taichi configuration")
        return _state["arch"]
    import taichi as ti

    kwargs = dict(default_fp=ti.f64, default_ip=ti.i32,
                  debug=debug, log_level=ti.WARN, offline_cache=True)
    if cpu_threads:
        kwargs["cpu_max_num_threads"] = int(cpu_threads)
    ti_arch = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "gpu": ti.gpu}[arch]
    ti.init(arch=ti_arch, **kwargs)
    actual = str(ti.lang.impl.current_cfg().arch).split(".")[-1]
    if arch in ("cuda", "vulkan") and actual != ("cuda" if arch == "cuda" else "vulkan"):
        raise RuntimeError(f"arch = {arch!r} was asked for but Taichi started on {actual!r}")
    _state.update(key=key, arch=actual, precision=precision)
    return actual


def restart_taichi() -> None:
    """Start Taichi again with the settings it runs with (every field is freed: a process
    that builds many simulations, such as the test suite, returns their memory). A no-op when
    Taichi has not been started."""
    if not _state:
        return
    arch, precision, cpu_threads, debug = _state["key"]
    _state.clear()
    init_taichi(arch, precision, cpu_threads, debug)


def stop_taichi() -> None:
    """Stop Taichi (every field is freed) and write the kernels this process compiled to
    Taichi's offline cache, as Taichi does itself only when it stops; a no-op when Taichi has
    not been started. A dask worker calls this when it closes (tibpm.study.worker):
    a worker the cluster closes never exits on its own, and the next sweep's workers would
    compile every kernel again (1.3 s more for a worker's first task of the default rheometer
    scene, results/sweep.md)."""
    if not _state:
        return
    import taichi as ti

    _state.clear()
    ti.reset()


@contextlib.contextmanager
def stdout_silenced(enabled: bool = True):
    """Keep what is written to stdout (file descriptor 1: Python and C alike) out of sight
    while the block runs, e.g. Taichi's banner under ``--quiet``; a no-op when not enabled."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no descriptor 1 (embedded interpreters): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def taichi_info() -> dict:
    """Arch, precision and Taichi version of the running Taichi, or {} before it starts."""
    if not _state:
        return {}
    import taichi as ti

    return {"arch": _state["arch"], "precision": _state["precision"],
            "taichi_version": ".".join(map(str, ti.__version__))}
