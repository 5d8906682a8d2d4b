"""The dask.distributed side of a study: a client, restartable task runs, one progress line.

:func:`connect` gives a ``distributed.Client``: to an existing scheduler (``dask scheduler`` /
``dask worker`` on other machines; over TLS with the client's certificates, as a plain
``tcp://`` one on another machine lets anyone who reaches it run code on the workers), or to a
new LocalCluster on 127.0.0.1 of worker processes with one thread each. :func:`run_tasks` runs :class:`Task` objects on it: a task whose output already
exists is skipped, a failed one is submitted again up to ``retries`` times and then reported
with its error, and every result is saved on the client the moment it arrives, so a dead
worker or a killed study loses only the tasks that were running. Workers need the same tibpm
installed; nothing has to be shared between the machines but the scheduler's address.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable

from tibpm.study.worker import WORKER_LOCK, dask_setup, start_taichi

__all__ = ["StudyError", "Task", "Outcome", "client_security", "connect", "describe_client",
           "plain_scheduler_risk", "run_tasks", "start_taichi_on_workers", "write_bytes",
           "WORKER_LOCK"]

CONNECT_TIMEOUT_S = 30.0   # s, to reach a scheduler, start a LocalCluster or see a worker
CLOSE_TIMEOUT_S = 20.0     # s, to close the client and the cluster
POLL_S = 1.0               # s: the longest wait for a task before the progress line is redrawn
WORKER_PRELOAD = "tibpm.study.worker"   # a LocalCluster's workers import tibpm at start


class StudyError(RuntimeError):
    """A study that cannot start or finish (bad sweep key, no scheduler, failed tasks)."""


def require_distributed():
    """The ``distributed`` module, or a StudyError that says how to install it."""
    try:
        import distributed
    except ImportError:
        raise StudyError("dask.distributed is not installed: pip install 'tibpm[cluster]' "
                         "(or pip install 'dask[distributed]')") from None
    return distributed


def _has_bokeh() -> bool:
    """The Dask dashboard's pages need bokeh (the scheduler serves the port without it)."""
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def worker_start_method() -> str:
    """How a LocalCluster starts its worker processes: ``fork`` on Linux while Taichi has not
    been started in this process, else ``spawn``.

    A forked worker begins with this process's imports (the preload's
    :func:`~tibpm.study.worker.dask_setup` runs here first), so it joins without importing
    dask, Taichi, tibpm and xarray again (``results/sweep.md``). A process
    forked after ``ti.init`` hangs in its own ``ti.init`` (Taichi's thread pool does not
    survive a fork), and fork is unsafe on macOS, so those start by spawn.
    """
    if not sys.platform.startswith("linux"):
        return "spawn"
    if "taichi" in sys.modules:
        from taichi.lang import impl

        if impl.get_runtime().prog is not None:
            return "spawn"
    return "fork"


PLAIN_SCHEMES = ("tcp", "ws")          # dask protocols that send everything in the clear
TLS_OPTIONS = "--tls-ca-file, --tls-cert and --tls-key"
_warned_addresses: set = set()


def _is_loopback(host: str) -> bool:
    """True for localhost and the loopback addresses (127.0.0.0/8, ::1); no name is looked up."""
    import ipaddress

    if host == "localhost" or host.endswith(".localhost"):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def plain_scheduler_risk(address: str) -> str | None:
    """The warning for a scheduler ``address`` that is unencrypted (``tcp://``, ``ws://`` or no
    protocol) and not on loopback, else None: decided from the address alone (nothing is
    resolved or connected)."""
    from urllib.parse import urlsplit

    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme.lower() not in PLAIN_SCHEMES:
        return None
    host = urlsplit("//" + rest).hostname or ""
    if _is_loopback(host):
        return None
    return (f"--scheduler {address}: plain {scheme}:// to another machine is neither "
            "encrypted nor authenticated: anyone who can reach that port can run any Python on "
            "every worker, as the user who started it; give the scheduler TLS certificates and "
            f"use tls://{rest} with {TLS_OPTIONS} (docs/sweeps.md)")


def warn_if_plain(address: str, stream=None) -> None:
    """Print :func:`plain_scheduler_risk`'s warning to ``stream`` (stderr), once per address."""
    risk = plain_scheduler_risk(address)
    if risk and address not in _warned_addresses:
        _warned_addresses.add(address)
        print(f"tibpm: warning: {risk}", file=stream or sys.stderr, flush=True)


def client_security(scheduler: str | None, ca_file: str | None = None, cert: str | None = None,
                    key: str | None = None):
    """The ``distributed.security.Security`` of a client of ``scheduler``, or None (plain).

    A ``tls://`` scheduler takes the CA file and the client's certificate (and key, unless it
    is in the certificate's file) given here or, where not given, from Dask's configuration
    (``distributed.comm.tls.ca-file``, ``distributed.comm.tls.client.cert`` / ``.key``); the
    TLS context is built here, so a missing or bad file is a StudyError that names it. TLS
    files without a ``tls://`` scheduler are a StudyError too (the LocalCluster listens on
    127.0.0.1 only).
    """
    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    named = " ".join(f"{k} {v}" for k, v in given.items() if v)
    tls = bool(scheduler) and scheduler.lower().startswith("tls://")
    if not tls:
        if named:
            where = f"--scheduler {scheduler} is not" if scheduler else "no --scheduler is"
            raise StudyError(f"{named}: {where} a tls:// address (tls://HOST:8786); the "
                             "LocalCluster listens on 127.0.0.1 only")
        return None
    from distributed.security import Security

    files = {name: value for name, value in
             zip(("tls_ca_file", "tls_client_cert", "tls_client_key"), (ca_file, cert, key))
             if value}
    security = Security(require_encryption=True, **files)
    missing = [opt for opt, field in (("--tls-ca-file", "tls_ca_file"),
                                      ("--tls-cert", "tls_client_cert"))
               if not getattr(security, field)]
    if missing:
        raise StudyError(f"--scheduler {scheduler}: a tls:// scheduler needs "
                         f"{' and '.join(missing)} (or distributed.comm.tls.* in Dask's "
                         "configuration)")
    named = " ".join(f"{k} {v}" for k, v in zip(given, (security.tls_ca_file,
                                                         security.tls_client_cert,
                                                         security.tls_client_key)) if v)
    try:
        security.get_connection_args("client")
    except (OSError, ValueError) as exc:   # ssl.SSLError is an OSError
        raise StudyError(f"{named}: not a usable CA file, certificate and key "
                         f"({type(exc).__name__}: {exc})") from None
    return security


def _scheduler_client(distributed, scheduler: str, timeout: float, security):
    """A client of a running scheduler, or a StudyError that says why there is none."""
    try:
        return distributed.Client(scheduler, timeout=timeout, security=security)
    except (OSError, TimeoutError) as exc:
        if security is not None:
            raise StudyError(f"--scheduler {scheduler}: no TLS connection (waited up to "
                             f"{timeout:g} s): the scheduler refused these certificates, or "
                             f"none answered ({exc})") from None
        raise StudyError(f"--scheduler {scheduler}: no scheduler answered within "
                         f"{timeout:g} s ({exc})") from None
    except TypeError as exc:   # a tls:// scheduler reached without a TLS context
        raise StudyError(f"--scheduler {scheduler}: {exc}") from None


def _local_cluster(distributed, workers: int | None, start_method: str | None):
    """A LocalCluster on 127.0.0.1 of ``workers`` processes, one thread each (see connect)."""
    import dask

    n = workers or os.cpu_count() or 1
    method = start_method or worker_start_method()
    if method not in ("fork", "spawn"):
        raise StudyError(f"start_method = {method!r}: expected 'fork' or 'spawn'")
    if method == "fork" and worker_start_method() != "fork":
        raise StudyError("start_method = 'fork': unsafe here (Taichi is started in "
                         "this process, or not on Linux); use 'spawn'")
    # a worker holds only the task it runs: the others wait on the scheduler for
    # whichever worker is free first
    with dask.config.set({"distributed.scheduler.worker-saturation": 1.0,
                          "distributed.worker.multiprocessing-method": method}):
        return distributed.LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
            preload=[WORKER_PRELOAD])


@contextlib.contextmanager
def connect(scheduler: str | None = None, workers: int | None = None,
            timeout: float | None = None, start_method: str | None = None,
            tls_ca_file: str | None = None, tls_cert: str | None = None,
            tls_key: str | None = None):
    """Yield a ``distributed.Client``; close it (and the cluster this made) on exit.

    scheduler: address of a running scheduler (``tls://HOST:8786``, ``tcp://HOST:8786`` or
    ``HOST:8786``; a plain one not on loopback is warned about, once, before connecting); None
    starts a LocalCluster on 127.0.0.1 of ``workers`` worker processes (default: the CPU
    count), one thread each, started by ``start_method`` (fork or spawn; default:
    :func:`worker_start_method`). tls_ca_file, tls_cert, tls_key: the client's TLS files for
    a ``tls://`` scheduler (:func:`client_security`). timeout: seconds to reach the scheduler
    (and to see its first worker); default ``CONNECT_TIMEOUT_S``.
    """
    if not scheduler and (start_method or worker_start_method()) == "fork":
        # the forked workers inherit these imports; Taichi's kernel decorators, which look up
        # their caller's module among every module imported, run before dask's 1000 modules
        dask_setup()
    distributed = require_distributed()
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    if workers is not None and workers < 1:
        raise StudyError(f"--workers {workers}: expected at least 1")
    if scheduler:
        warn_if_plain(scheduler)
    security = client_security(scheduler, tls_ca_file, tls_cert, tls_key)
    cluster = None
    try:
        if scheduler:
            client = _scheduler_client(distributed, scheduler, timeout, security)
        else:
            cluster = _local_cluster(distributed, workers, start_method)
            client = distributed.Client(cluster, timeout=timeout)
    except StudyError:
        raise
    except Exception as exc:  # a LocalCluster that does not start: say why
        if cluster is not None:
            cluster.close(timeout=CLOSE_TIMEOUT_S)
        raise StudyError(f"could not start a LocalCluster of {workers or os.cpu_count()} "
                         f"workers: {type(exc).__name__}: {exc}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            if cluster is not None:
                raise StudyError(f"the LocalCluster's workers did not start within "
                                 f"{timeout:g} s") from None
            tls = " --tls-ca-file PEM --tls-cert PEM --tls-key KEY" if security else ""
            raise StudyError(f"--scheduler {scheduler}: no worker joined within {timeout:g} s "
                             f"(start some with: dask worker {scheduler} --nthreads 1{tls})"
                             ) from None
        yield client
    finally:
        client.close(timeout=CLOSE_TIMEOUT_S)
        if cluster is not None:
            cluster.close(timeout=CLOSE_TIMEOUT_S)


def scheduler_info(client) -> dict:
    """The scheduler's info with every worker (some dask versions list 5 unless asked)."""
    try:
        return client.scheduler_info(n_workers=-1)
    except TypeError:  # a dask that lists them all and takes no argument
        return client.scheduler_info()


def start_taichi_on_workers(client, arch: str) -> list:
    """Queue :func:`~tibpm.study.worker.start_taichi` on every worker there is now, one task
    pinned to each and ahead of any other: a worker starts Taichi (holding the worker
    process's GIL) while the client plans, not inside its first task. Returns the futures (a
    start that fails is not waited for: the first task on that worker then reports the error;
    a worker that joins later starts Taichi in its first task)."""
    tag = uuid.uuid4().hex[:8]   # as run_tasks tags its keys
    return [client.submit(start_taichi, arch, key=f"tibpm-start-taichi-{tag}-{n}",
                          workers=[address], allow_other_workers=False, pure=False,
                          priority=100)
            for n, address in enumerate(scheduler_info(client).get("workers", {}))]


def describe_client(client) -> str:
    """One line: scheduler address, workers, threads, and the dashboard when one is up."""
    info = scheduler_info(client)
    workers = info.get("workers", {})
    threads = sum(w.get("nthreads", 1) for w in workers.values())
    text = (f"scheduler {client.scheduler.address}: {len(workers)} worker(s), "
            f"{threads} thread(s)")
    if "dashboard" in info.get("services", {}) and _has_bokeh():
        text += f"; dashboard {client.dashboard_link}"
    return text


# ----------------------------------------------------------------------------- tasks
@dataclass
class Task:
    """One unit of work.

    ``fn(*args, *[value of each key in needs])`` runs on a worker and must be picklable;
    ``save(result)`` runs on the client as soon as the result arrives (write it to disk) and
    returns the value that tasks needing this one receive; ``exists()`` says whether a valid
    output is already there (the task is then skipped and ``load()`` gives its value).
    ``unit``: what the progress line counts it as part of (a sweep's combination, whose
    measurement and record are two tasks); "" its own key; None: not counted (a setup that
    several units share).
    """

    key: str
    fn: Callable
    args: tuple = ()
    needs: tuple = ()
    exists: Callable[[], bool] = lambda: False
    save: Callable[[Any], Any] = lambda result: result
    load: Callable[[], Any] = lambda: None
    priority: int = 0      # dask priority: a worker with several ready tasks runs higher first
    unit: str | None = ""

    @property
    def counted_as(self) -> str | None:
        return self.key if self.unit == "" else self.unit


@dataclass
class Outcome:
    """What :func:`run_tasks` did: keys run now, skipped (output existed), failed (key →
    error text), attempts per key, the wall time in s, and the units the progress line counts
    (unit → its task keys, :attr:`Task.unit`)."""

    ran: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: dict = field(default_factory=dict)
    attempts: dict = field(default_factory=dict)
    wall_time: float = 0.0
    units: dict = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return not self.failed

    def unit_counts(self, running_keys=()) -> dict:
        """Units by state: ``done`` (every task ran or existed), ``existed`` (every task
        existed), ``failed`` (a task failed), ``running`` (a task in ``running_keys``), and
        ``queued`` (the rest); ``total``."""
        ran, skipped, running = set(self.ran), set(self.skipped), set(running_keys)
        counts = dict(total=len(self.units), done=0, existed=0, failed=0, running=0, queued=0)
        for keys in self.units.values():
            if all(k in skipped for k in keys):
                counts["existed"] += 1
                counts["done"] += 1
            elif all(k in ran or k in skipped for k in keys):
                counts["done"] += 1
            elif any(k in self.failed for k in keys):
                counts["failed"] += 1
            elif any(k in running for k in keys):
                counts["running"] += 1
            else:
                counts["queued"] += 1
        return counts


class ProgressLine:
    """Done, running, failed, queued and time left on one line, counted in units (a sweep's
    combinations, not its internal tasks; rewritten in place on a terminal; elsewhere a new
    line whenever a count changes)."""

    def __init__(self, label: str, total: int, skipped: int, enabled: bool = True,
                 stream=None):
        self.label, self.total, self.skipped = label, total, skipped
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self._last = None

    def show(self, ran: int, running: int, failed: int, queued: int):
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        done = self.skipped + ran
        left = self.total - done - failed
        eta = f"about {elapsed / ran * left:.0f} s left" if ran and left else "time left: ?"
        if not left:
            eta = "finished"
        counts = (f"{self.label}: {done}/{self.total} done ({self.skipped} existed), "
                  f"{running} running, {failed} failed, {queued} queued")
        if self.tty:
            self.stream.write(f"\r{counts}, {elapsed:.0f} s elapsed, {eta}\x1b[K")
            self.stream.flush()
        elif counts != self._last:
            print(f"{counts}, {elapsed:.1f} s elapsed, {eta}", file=self.stream, flush=True)
        self._last = counts

    def close(self):
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


class _TaskRun:
    """The state of one :func:`run_tasks`: the values of tasks done (key → value), the tasks
    waiting for others, and the futures on the cluster (dask key → (future, task))."""

    def __init__(self, client, out: Outcome, retries: int):
        self.client, self.out, self.retries = client, out, retries
        self.values: dict[str, Any] = {}
        self.waiting: list[Task] = []
        self.live: dict = {}
        self.tag = uuid.uuid4().hex[:8]

    def submit(self, task: Task):
        n = self.out.attempts.get(task.key, 0) + 1
        self.out.attempts[task.key] = n
        fut = self.client.submit(task.fn, *task.args, *[self.values[k] for k in task.needs],
                                 key=f"tibpm-{task.key}-{self.tag}-{n}", pure=False,
                                 priority=task.priority)
        self.live[fut.key] = (fut, task)

    def submit_ready(self):
        """Submit every waiting task whose needs are done; fail those whose needs failed."""
        for task in list(self.waiting):
            lost = [k for k in task.needs if k in self.out.failed]
            if lost:
                self.waiting.remove(task)
                self.out.failed[task.key] = f"not run: it needs task {lost[0]}, which failed"
            elif all(k in self.values for k in task.needs):
                self.waiting.remove(task)
                self.submit(task)

    def running(self) -> set:
        """The keys of the tasks on a worker now (a finished one not yet collected counts as
        running)."""
        try:
            busy = {k for keys in self.client.processing().values() for k in keys}
        except Exception:  # the scheduler is busy or gone: show what we know
            busy = set()
        return {task.key for key, (fut, task) in self.live.items()
                if key in busy or fut.done()}

    def collect(self, fut):
        """Save the result of a finished future, or submit its task again, or fail it."""
        out = self.out
        _, task = self.live.pop(fut.key)
        if fut.status == "finished":
            try:
                self.values[task.key] = task.save(fut.result(timeout=CONNECT_TIMEOUT_S))
                out.ran.append(task.key)
            except Exception as exc:  # saving failed (disk full, bad result)
                out.failed[task.key] = f"result not saved: {type(exc).__name__}: {exc}"
        else:
            exc = fut.exception(timeout=CONNECT_TIMEOUT_S)
            if out.attempts[task.key] <= self.retries:
                self.submit(task)
            else:
                out.failed[task.key] = (f"{type(exc).__name__}: {exc} (after "
                                        f"{out.attempts[task.key]} attempt(s))")
        fut.release()

    def cancel_all(self, reason: str):
        for fut, task in self.live.values():
            fut.cancel()
            self.out.failed[task.key] = reason
        self.live.clear()


def run_tasks(client, tasks: list[Task], retries: int = 2, timeout: float | None = None,
              progress: bool = True, label: str = "tasks", stream=None,
              started: Callable[[], Any] | None = None) -> Outcome:
    """Run ``tasks`` on ``client``; return an :class:`Outcome` (it does not raise for failed
    tasks: the caller reports them).

    retries: extra attempts of a task that raised or whose worker died (dask itself moves a
    task off a dead worker a few times first; then it fails with ``KilledWorker``).
    timeout: seconds without any task finishing after which the running ones are cancelled
    and reported as failed (None: wait as long as they run). started: called once, after the
    first tasks are submitted.
    """
    distributed = require_distributed()
    if retries < 0:
        raise StudyError(f"--retries {retries}: expected 0 or more")
    t0 = time.perf_counter()
    out = Outcome()
    run = _TaskRun(client, out, retries)
    for task in tasks:
        if task.counted_as is not None:
            out.units.setdefault(task.counted_as, []).append(task.key)
        if task.exists():
            out.skipped.append(task.key)
            run.values[task.key] = task.load()
        else:
            run.waiting.append(task)
    first = out.unit_counts()
    line = ProgressLine(label, first["total"], first["existed"], progress, stream)
    last_finish = time.perf_counter()
    try:
        run.submit_ready()
        if started is not None and run.live:
            started()
        line.show(first["done"] - first["existed"], 0, 0, first["total"] - first["done"])
        while run.live:
            futures = [fut for fut, _ in run.live.values()]
            try:  # returns as soon as one is done
                distributed.wait(futures, timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                pass
            batch = [fut for fut in futures if fut.done()]
            for fut in batch:
                run.collect(fut)
                last_finish = time.perf_counter()
            if batch:
                run.submit_ready()
            elif timeout is not None and time.perf_counter() - last_finish > timeout:
                run.cancel_all(f"no task finished within {timeout:g} s; cancelled")
            counts = out.unit_counts(run.running() if progress else ())
            line.show(counts["done"] - counts["existed"], counts["running"], counts["failed"],
                      counts["queued"])
        for task in run.waiting:  # only left when a needed task never produced a value
            out.failed.setdefault(task.key, "not run: a task it needs did not finish")
    except BaseException:  # Ctrl-C: what is saved stays saved; stop what is running
        for fut, _ in run.live.values():
            fut.cancel()
        raise
    finally:
        line.close()
        out.wall_time = time.perf_counter() - t0
    return out


def write_bytes(path, data: bytes):
    """Write ``data`` to ``path`` through ``path.part`` and an atomic rename (a killed study
    leaves either no file or the whole one)."""
    from pathlib import Path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
