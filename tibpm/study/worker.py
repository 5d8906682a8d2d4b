"""A dask worker preload: the imports every tibpm task needs, done when the worker starts.

A fresh worker process spends about a second importing Taichi, tibpm's engine and xarray and
loading xarray's netCDF engine on first use; with this preload it does so before it joins the
scheduler, not inside its first task. The LocalCluster of ``tibpm sweep`` uses it; start
workers on other machines with ``dask worker ADDRESS --nthreads 1 --preload
tibpm.study.worker`` (optional: a worker without it does the same on its first task).
Taichi itself is started in the thread that runs the tasks (``tibpm.runtime.init_taichi``,
once per process: by a sweep's first task on the worker, ``tibpm.study.scene_sweep.
start_taichi_on_workers``), on as many CPU threads as the worker has, and BLAS and OpenMP
are held to that count too (:func:`limit_native_threads`). When the worker closes, Taichi is
stopped, which writes the kernels it compiled to Taichi's offline cache
(``tibpm.runtime.stop_taichi``).
"""

from __future__ import annotations


def limit_native_threads(threads: int) -> bool:
    """Hold this process's BLAS and OpenMP pools (numpy's and scipy's OpenBLAS) to ``threads``;
    False where threadpoolctl is not installed. Dask's nanny sets OMP_NUM_THREADS=1 for its
    workers, but a forked worker inherits the pools numpy started with every core: two workers
    on 2 cores ran 2 BLAS threads each, and two processes doing so took 0.82–0.92 s for a
    record task of the 6×6×10 slab (its sparse and dense solves) against 0.19 s with one
    thread each (results/sweep.md)."""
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

    from tibpm.scenes.loader import runner_registry
    from tibpm.study.scene_sweep import warm_reader

    runner_registry()   # every scene's runner module
    warm_reader()
    if worker is not None:
        limit_native_threads(worker.state.nthreads)


def dask_teardown(worker=None):
    """Stop Taichi when the worker closes: its compiled kernels go to the offline cache, so
    the next sweep's workers load them instead of compiling them again."""
    from tibpm.runtime import stop_taichi

    stop_taichi()
