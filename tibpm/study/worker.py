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
import os
import socket
import tempfile
import threading
import time
from dataclasses import dataclass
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


def run_scene(scene, arch: str = "cpu", shared: dict | None = None, measured=None,
              checkpoint: TaskCheckpoint | None = None) -> bytes:
    """Run one scene on this worker; return the record's bytes (netCDF). shared, measured:
    the runner's shared setup and measurement, when they ran as tasks of their own;
    checkpoint: where and how often the run checkpoints, and resumes from (a task retried
    after its worker died goes on from its last checkpoint)."""
    with _on_worker(arch):
        runner = _runner(scene)
        kwargs = {"progress": False}
        if checkpoint is not None:
            kwargs["checkpoints"] = checkpoint.open(scene)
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


# ----------------------------------------------------------------------------- checkpoints
@dataclass(frozen=True)
class TaskCheckpoint:
    """A sweep task's checkpoints: the file (``OUT/tasks/TASK.checkpoint.npz``, an absolute
    path every worker must reach: the same machine, or a shared file system), the interval
    (``--checkpoint-every``: ``10min``, ``500`` steps, ``0.5s`` simulated) and the task's log
    (``OUT/tasks/TASK.log``), to which each attempt appends where it started from, each
    checkpoint it wrote and its end."""

    path: str
    every: str
    log: str

    def note(self, text: str):
        """Append one line to the task's log: UTC time, host and process, ``text``."""
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        Path(self.log).parent.mkdir(parents=True, exist_ok=True)
        with open(self.log, "a", encoding="utf-8") as fh:
            fh.write(f"{stamp} {socket.gethostname()} pid {os.getpid()}: {text}\n")

    def open(self, scene):
        """The run's :class:`~tibpm.scenes.checkpoints.SceneCheckpoints`, resumed from the
        checkpoint file where one of this same scene is there. One that cannot be read, or is
        of another scene (a sweep whose scene changed), is logged and the task starts from
        zero (its first checkpoint replaces the file)."""
        from tibpm.scenes.checkpoints import Interval, SceneCheckpoints, phase_text, \
            read_scene_checkpoint
        from tibpm.scenes.schema import SceneError

        path = Path(self.path)
        path.parent.mkdir(parents=True, exist_ok=True)
        resumed = None
        if path.exists():
            try:
                state = read_scene_checkpoint(path)
            except SceneError as exc:
                self.note(f"checkpoint not used ({exc}); started from zero")
            else:
                if state.get("scene_toml") != scene.to_toml():
                    self.note(f"checkpoint {path.name} is of another scene; started from zero")
                else:
                    resumed = state
        if resumed is None and not path.exists():
            self.note("started from zero")
        elif resumed is not None:
            within = resumed.get("within")
            where = (f"step {resumed['step']} of phase {phase_text(within['key'])}"
                     if within is not None else "the end of a phase (step 0 of the next)")
            self.note(f"resumed from {where}, {len(resumed['rows'])} row(s) done "
                      f"(checkpoint {path.name})")
        return SceneCheckpoints(path, Interval.parse(self.every), scene, resumed,
                                note=self.note)

