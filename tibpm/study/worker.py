"""What runs on a dask worker: the preload, Taichi and the native thread pools held to the
worker's thread count, one scene at a time, and the tasks of a sweep.

As a preload (``dask worker ADDRESS --nthreads 1 --preload tibpm.study.worker``; the
LocalCluster of ``tibpm sweep`` uses it) :func:`dask_setup` does the imports every task needs
and loads xarray's netCDF engine before the worker joins the scheduler, not inside its first
task (optional: a worker without it does the same on its first task), and holds BLAS and
OpenMP to the worker's thread count (:func:`limit_native_threads`). Taichi is started in the
thread that runs the tasks, once per process, on as many CPU threads as the worker has
(:func:`start_taichi`, queued on every worker by
:func:`tibpm.study.cluster.start_taichi_on_workers`, else by the first task). When the worker
closes, :func:`dask_teardown` stops Taichi, which writes the kernels it compiled to Taichi's
offline cache.
"""

from __future__ import annotations

import contextlib
import tempfile
import threading
from pathlib import Path

# One run at a time in a worker process: Taichi's runtime and sys.stdout are process-global,
# whatever number of threads the worker was started with.
WORKER_LOCK = threading.Lock()
# what a runner keeps between the tasks of one worker process (built kernels): its ``cache``
_WORKER_CACHE: dict = {}


# ----------------------------------------------------------------------------- the preload
def limit_native_threads(threads: int) -> bool:
    """Hold this process's BLAS and OpenMP pools (numpy's and scipy's OpenBLAS) to ``threads``;
    False where threadpoolctl is not installed. Dask's nanny sets OMP_NUM_THREADS=1 for its
    workers, but a forked worker inherits the pools numpy started with every core, and
    workers whose BLAS threads outnumber the cores slow each other's sparse and dense solves
    (results/sweep.md)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return False
    threadpool_limits(limits=max(1, int(threads)))
    return True


def dask_setup(worker=None):
    """Import the engine, the scenes and the analysis their tasks use, write and read one tiny
    netCDF file, and hold the native thread pools to the worker's thread count."""
    import tibpm.engine  # noqa: F401  (Taichi and the kernels' modules)
    import tibpm.mechanics.network_solver  # noqa: F401  (scipy.sparse.linalg: static β, costs)
    import tibpm.analysis.oscillation  # noqa: F401  (the moduli fits)
    import tibpm.io.record  # noqa: F401
    import tibpm.mechanics.stable_dt  # noqa: F401
    import tibpm.scenes  # noqa: F401  (every scene's runner module)

    warm_reader()
    if worker is not None:
        limit_native_threads(worker.state.nthreads)


def dask_teardown(worker=None):
    """Stop Taichi when the worker closes: its compiled kernels go to the offline cache, so
    the next sweep's workers load them instead of compiling them again."""
    from tibpm.runtime import stop_taichi

    stop_taichi()


def warm_reader():
    """Write and open one tiny netCDF file: the first of a process loads xarray's engines,
    which a worker does at its start (:func:`dask_setup`) and the client while the first tasks
    run, not at the join."""
    import xarray as xr

    with tempfile.TemporaryDirectory(prefix="tibpm-warm-") as tmp:
        path = Path(tmp) / "warm.nc"
        xr.Dataset({"x": ("x", [0.0])}).to_netcdf(path, engine="netcdf4")
        with xr.open_dataset(path) as ds:
            ds.load()


# ----------------------------------------------------------------------------- one run
def local_file_locks():
    """A context in which xarray locks netCDF files with this process's own locks: under a
    dask.distributed client (on a worker, or on the client while it collects) it would take
    a dask.distributed Lock, a scheduler round trip per file access. Every file here is
    written and read by one process, one task at a time."""
    import dask

    return dask.config.set(scheduler="synchronous")


def worker_threads() -> int | None:
    """The thread count of the dask worker this runs on (None outside a worker): Taichi's CPU
    threads there. Taichi's own default is every core, so N workers on N cores would run
    N × N threads (results/sweep.md)."""
    try:
        from distributed import get_worker

        return int(get_worker().state.nthreads)
    except (ImportError, ValueError, AttributeError):
        return None


@contextlib.contextmanager
def _on_worker(arch: str):
    """One scene at a time in this process, with Taichi started (once per process, on as
    many CPU threads as the worker has: :func:`worker_threads`)."""
    from tibpm.runtime import init_taichi

    with WORKER_LOCK, local_file_locks():
        init_taichi(arch=arch, cpu_threads=worker_threads())
        yield


def _runner(scene):
    from tibpm.scenes import RUNNERS

    return RUNNERS[scene.runner]


# ----------------------------------------------------------------------------- the tasks
def start_taichi(arch: str = "cpu") -> str:
    """Start Taichi on this worker (a no-op once it runs); return the arch in use."""
    from tibpm.runtime import taichi_info

    with _on_worker(arch):
        return taichi_info()["arch"]


def run_scene(scene, arch: str = "cpu", shared: dict | None = None, measured=None) -> bytes:
    """Run one scene on this worker; return the record's bytes (netCDF). shared, measured:
    the runner's shared setup and measurement, when they ran as tasks of their own."""
    with _on_worker(arch):
        runner = _runner(scene)
        kwargs = {"progress": False}
        if "echo" in runner.run_keywords:
            kwargs["echo"] = None
        if shared is not None:
            kwargs["shared"] = shared
        if measured is not None:
            kwargs["measured"] = measured
        if "cache" in runner.run_keywords:
            kwargs["cache"] = _WORKER_CACHE
        with tempfile.TemporaryDirectory(prefix="tibpm-task-") as tmp:
            return Path(runner.run(scene, tmp, **kwargs)).read_bytes()


def measure_scene(scene, arch: str = "cpu"):
    """The runner's ``measure(scene, cache)`` on this worker (what its record is made of,
    without the shared setup)."""
    with _on_worker(arch):
        return _runner(scene).measure(scene, _WORKER_CACHE)


def measure_setup(scene, arch: str = "cpu") -> dict:
    """The runner's ``shared_setup(scene)`` on this worker."""
    with _on_worker(arch):
        return _runner(scene).shared_setup(scene)
