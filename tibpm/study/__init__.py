"""Studies on dask.distributed: scene sweeps and batch calibration, one task per run.

- :mod:`tibpm.study.worker`: what runs on a worker (the dask preload, Taichi's start, one
  scene at a time, the sweep's tasks); it imports nothing else of this package.
- :mod:`tibpm.study.cluster`: the client (a LocalCluster of worker processes, or an existing
  scheduler), and :func:`~tibpm.study.cluster.run_tasks`, which skips tasks whose output
  exists, retries failed ones a bounded number of times, writes every result on the client as
  soon as it arrives and shows progress on one line.
- :mod:`tibpm.study.scene_sweep`: every combination of swept scene keys as a task
  (``tibpm sweep``), the records joined with xarray.
- :mod:`tibpm.study.batch_calibrate`: ``tibpm calibrate FILES... --scheduler``, one fit per
  data file.

Needs the ``cluster`` extra (``pip install -e ".[cluster]"``); dask is imported only when a
study starts.
"""

from tibpm.study.cluster import StudyError

__all__ = ["StudyError"]
