"""Studies on dask.distributed: ``tibpm sweep`` and batch calibration.

Facts checked:
- the plan: every combination of the ``--over`` values is one task; ``run.omega`` (a list in
  the scene) is split one value per task and joined along the record's own ``omega``; other
  keys become dimensions; bad keys and values stop before any cluster starts;
- loopback, a LocalCluster of 2 worker processes: a tiny rheometer sweep split over ω gives
  the same moduli and β as the scene's own sequential run (1e-10 relative), with β measured by
  one task beside the frequencies' measurements; run again it runs nothing; a changed scene
  reuses no record;
- a task that fails (an unstable time step) is retried a bounded number of times, then
  reported with its error, and the other records are kept;
- a worker killed mid-sweep, then the sweep itself killed: every record written before is
  still there, unchanged and valid, and a rerun runs exactly the missing tasks;
- against a scheduler started separately on 127.0.0.1 (``dask scheduler``, ``dask worker``);
- batch calibration: one parameter file and one table row per data file, the same
  parameters as the single-file ``tibpm calibrate``.
Every cluster operation has a timeout; clusters and processes are closed in fixtures.
"""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from tibpm.scenes.loader import SceneError  # noqa: E402
from tibpm.study.cluster import connect, run_tasks  # noqa: E402
from tibpm.study.scene_sweep import parse_over, plan_sweep, run_sweep  # noqa: E402

TIMEOUT = 60.0                        # s: no cluster wait in these tests may last longer
TINY_RHEOMETER = [("packing.cells", [3, 3, 3]), ("run.periods", 2.0),
                  ("run.samples_per_period", 16), ("run.quasi_static_ratio", 5.0)]
OMEGAS = [1.0, 10.0, 100.0]           # rad/s
STRETCHES = [round(0.001 * n, 3) for n in range(1, 7)]    # 6 free-vibration tasks
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def client():
    with connect(None, workers=2, timeout=TIMEOUT) as c:
        yield c


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc):
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=20)


# ----------------------------------------------------------------------------- the plan
def test_parse_over_values_and_errors():
    assert parse_over("run.omega=0.6,10") == ("run.omega", [0.6, 10])
    assert parse_over("packing.cells=[4,4,5],[4,4,6]") == ("packing.cells",
                                                           [[4, 4, 5], [4, 4, 6]])
    assert parse_over("law.integrator=exponential,trapezoidal")[1] == ["exponential",
                                                                       "trapezoidal"]
    for bad, why in (("run.omega", "expected section.key=value1"),
                     ("run.omega=", "one or more values"), ("run.omega=1,1", "given twice")):
        with pytest.raises(SceneError, match=why):
            parse_over(bad)


def test_plan_splits_list_keys_and_makes_dimensions():
    base, axes, tasks = plan_sweep("oscillatory_shear", TINY_RHEOMETER,
                                   ["run.omega=1,10,100", "bonds.alpha=1.0,0.5"])
    assert [(a.key, a.split, a.dim) for a in axes] == [("run.omega", True, "omega"),
                                                       ("bonds.alpha", False, "bonds_alpha")]
    assert len(tasks) == 6
    assert [t.scene["run"]["omega"] for t in tasks[:2]] == [[1.0], [1.0]]
    assert tasks[1].scene["bonds"]["alpha"] == 0.5
    assert len({t.name for t in tasks}) == 6
    # β does not depend on ω: one setup per α, shared by that α's three frequencies
    assert len({t.setup for t in tasks}) == 2 and all(t.setup for t in tasks)
    assert {t.setup for t in tasks if t.scene["bonds"]["alpha"] == 0.5} == {tasks[1].setup}


def test_plan_rejects_bad_keys_and_values_before_a_cluster():
    with pytest.raises(SceneError, match=r"run\.omega\[0\] = -1.*> 0"):
        plan_sweep("oscillatory_shear", TINY_RHEOMETER, ["run.omega=1,-1"])
    with pytest.raises(SceneError, match="unknown key run.omegas"):
        plan_sweep("oscillatory_shear", (), ["run.omegas=1,2"])
    with pytest.raises(SceneError, match="swept twice"):
        plan_sweep("oscillatory_shear", (), ["run.omega=1", "run.omega=2"])


# ----------------------------------------------------------------------------- loopback
@pytest.fixture(scope="module")
def rheometer_sweep(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    t0 = time.perf_counter()
    res = run_sweep(client, "oscillatory_shear", [("run.omega", OMEGAS)], TINY_RHEOMETER,
                    out=out, timeout=TIMEOUT, progress=False)
    return out, res, time.perf_counter() - t0


def test_loopback_sweep_equals_the_sequential_scene(taichi, rheometer_sweep, tmp_path):
    import xarray as xr

    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear as osc

    out, res, wall = rheometer_sweep
    assert res.outcome.complete, res.outcome.failed
    # per frequency a measurement (it needs no β) and a record; β measured by one task
    names = [f"omega={json.dumps(w)}" for w in OMEGAS]
    assert sorted(res.outcome.ran) == sorted(names + [f"measure-{n}" for n in names]
                                             + [f"setup-{res.tasks[0].setup}"])
    assert len(list((out / "setup").glob("*.json"))) == 1
    ds = xr.open_dataset(res.path).load()
    assert list(ds.omega.values) == OMEGAS and json.loads(ds.sweep_dimensions) == {
        "omega": "run.omega"}
    scene = load_scene("oscillatory_shear", TINY_RHEOMETER + [("run.omega", OMEGAS)])
    ref = xr.open_dataset(osc.run(scene, tmp_path, progress=False, echo=None)).load()
    for var in ("storage_modulus", "loss_modulus", "micro_macro_factor", "steps"):
        np.testing.assert_allclose(ds[var].values, ref[var].values, rtol=1e-10, err_msg=var)
    assert ds.storage_modulus.attrs["units"] == "Pa"
    assert wall < 60
    # the scheduler's cost estimate is the steps each frequency ran, and the dearest go first
    from tibpm.study.scene_sweep import by_cost

    costs = {t.name: osc.task_cost(t.scene) for t in res.tasks}
    assert [costs[f"omega={json.dumps(w)}"] for w in OMEGAS] == list(ref.steps.values)
    ordered = [costs[t.name] for t in by_cost(res.tasks)]
    assert ordered == sorted(ordered, reverse=True) and len(set(ordered)) > 1


def test_rerun_runs_nothing_and_a_changed_scene_reuses_no_record(client, rheometer_sweep):
    out, first, _ = rheometer_sweep
    stamps = {p: p.stat().st_mtime_ns for p in (out / "tasks").glob("*.nc")}
    again = run_sweep(client, "oscillatory_shear", [("run.omega", OMEGAS)], TINY_RHEOMETER,
                      out=out, timeout=TIMEOUT, progress=False)
    # the setup, and each frequency's measurement and record
    assert again.outcome.ran == [] and len(again.outcome.skipped) == 2 * len(OMEGAS) + 1
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    from tibpm.study.scene_sweep import record_is_valid, sweep_tasks

    changed = plan_sweep("oscillatory_shear", TINY_RHEOMETER + [("run.strain_amplitude", 2e-3)],
                         [("run.omega", OMEGAS)])[2]
    assert not any(record_is_valid(out / "tasks" / f"{t.name}.nc", t.scene) for t in changed)
    assert not any(j.exists() for j in sweep_tasks(changed, out, "cpu"))


def test_progress_counts_records_and_the_wall_time_is_the_sweeps(client, rheometer_sweep):
    """Three frequencies are three records on the progress line (not the 7 cluster tasks:
    a shared β and each frequency's measurement and record; one record removed, the rerun
    runs its two), and the joined record's wall time adds this run to the earlier runs of
    the same sweep in the folder."""
    import io

    import xarray as xr

    from tibpm.study.scene_sweep import WALL_LOG

    out, first, first_wall = rheometer_sweep
    before = json.loads((out / WALL_LOG).read_text())
    (entry,) = [e for e in before.values()]
    assert entry["wall_time_s"] >= 0.9 * first_wall     # the first run's (maybe a rerun's too)
    (out / "tasks" / f"omega={json.dumps(OMEGAS[1])}.nc").unlink()   # one record to run
    stream = io.StringIO()
    t0 = time.perf_counter()
    again = run_sweep(client, "oscillatory_shear", [("run.omega", OMEGAS)], TINY_RHEOMETER,
                      out=out, timeout=TIMEOUT, progress=True, stream=stream)
    wall = time.perf_counter() - t0
    lines = stream.getvalue().splitlines()
    assert lines and all("/3 done" in line for line in lines), lines
    assert "sweep: 2/3 done (2 existed)" in lines[0] and "1 queued" in lines[0]
    assert "sweep: 3/3 done (2 existed)" in lines[-1]
    assert again.outcome.unit_counts()["total"] == 3
    ds = xr.open_dataset(again.path)
    assert ds.attrs["sweep_invocations"] == entry["invocations"] + 1
    # this run's part: all but joining and writing the record (0.2 s of a 4.4 s rerun here)
    assert entry["wall_time_s"] + 0.5 * wall <= ds.attrs["wall_time_s"] <= \
        entry["wall_time_s"] + wall
    tasks = [xr.open_dataset(out / "tasks" / f"{t.name}.nc").attrs["wall_time_s"]
             for t in again.tasks]
    assert abs(ds.attrs["sweep_task_wall_time_s"] - sum(tasks)) < 1e-9


def test_an_interrupted_sweep_says_which_records_it_kept(tmp_path, capsys, monkeypatch):
    """Ctrl-C in a sweep: exit 130, the number of records kept in OUT/tasks (the finished
    ones of the plan) and the command that runs the rest."""
    import contextlib

    import xarray as xr

    from tibpm.cli.main import main

    overs = ["run.stretch=0.01,0.02,0.03"]
    tasks = plan_sweep("free_vibration", (), overs)[2]

    def interrupted(*args, **kwargs):
        (tmp_path / "tasks").mkdir()
        xr.Dataset(attrs={"scene_toml": tasks[1].scene.to_toml(), "status": "complete"}
                   ).to_netcdf(tmp_path / "tasks" / f"{tasks[1].name}.nc")
        raise KeyboardInterrupt

    monkeypatch.setattr("tibpm.study.cluster.connect",
                        lambda *a, **k: contextlib.nullcontext(None))
    monkeypatch.setattr("tibpm.study.scene_sweep.run_sweep", interrupted)
    rc = main(["sweep", "free_vibration", "--over", overs[0], "--out", str(tmp_path),
               "--quiet"])
    err = capsys.readouterr().err
    assert rc == 130, err
    assert f"1 of 3 records are kept in {(tmp_path / 'tasks').resolve()} ({tasks[1].name})" \
        in err
    assert "run the same command again to run only the missing ones" in err
    assert "Traceback" not in err


def test_failed_task_is_retried_then_reported_and_others_kept(client, tmp_path, capsys):
    res = run_sweep(client, "free_vibration", [("time.safety_factor", [0.7, 5.0])],
                    out=tmp_path, retries=1, timeout=TIMEOUT, progress=False)
    assert res.path is None
    assert res.outcome.ran == ["time_safety_factor=0.7"]
    assert list(res.outcome.failed) == ["time_safety_factor=5.0"]
    err = res.outcome.failed["time_safety_factor=5.0"]
    assert "InstabilityError" in err and "after 2 attempt(s)" in err
    assert (tmp_path / "tasks" / "time_safety_factor=0.7.nc").is_file()
    assert res.outcome.attempts == {"time_safety_factor=0.7": 1, "time_safety_factor=5.0": 2}


def test_two_keys_give_two_dimensions_in_the_order_given(client, tmp_path):
    import xarray as xr

    res = run_sweep(client, "free_vibration", ["run.stretch=0.02,0.01",
                                               "bonds.lambda=1.05,1.1,1.2"],
                    out=tmp_path, timeout=TIMEOUT, progress=False)
    assert res.outcome.complete, res.outcome.failed
    ds = xr.open_dataset(res.path).load()
    assert ds.mean_bond_strain.dims == ("run_stretch", "bonds_lambda", "time")
    assert list(ds.run_stretch.values) == [0.02, 0.01]
    assert list(ds.bonds_lambda.values) == [1.05, 1.1, 1.2]
    assert ds.run_stretch.attrs["long_name"] == "swept scene key run.stretch"
    for i, stretch in enumerate([0.02, 0.01]):
        for j, lam in enumerate([1.05, 1.1, 1.2]):
            one = xr.open_dataset(tmp_path / "tasks" /
                                  f"run_stretch={stretch}__bonds_lambda={lam}.nc").load()
            np.testing.assert_array_equal(ds.mean_bond_strain.values[i, j],
                                          one.mean_bond_strain.values)
        np.testing.assert_allclose(ds.mean_bond_strain.values[i, :, 0], stretch, rtol=1e-9)


def test_run_tasks_bounds_retries_and_timeout(client):
    from tibpm.study.cluster import Task

    out = run_tasks(client, [Task("boom", _raise), Task("slow", time.sleep, (6,))], retries=2,
                    timeout=2.0, progress=False)
    assert out.attempts["boom"] == 3 and "ValueError: planted" in out.failed["boom"]
    assert "no task finished within 2 s" in out.failed["slow"]


def _raise():
    raise ValueError("planted")


# ----------------------------------------------------------------------------- killed
def _valid_records(task_dir: Path) -> dict:
    import xarray as xr

    found = {}
    for p in sorted(task_dir.glob("*.nc")):
        with xr.open_dataset(p) as ds:         # raises on a torn file
            assert ds.attrs["status"] == "complete", p
        found[p.stem] = (p.stat().st_mtime_ns, p.read_bytes())
    return found


def _worker_pids(parent: int) -> list[int]:
    import psutil

    # spawned workers run multiprocessing's spawn_main; forked ones (tibpm's default on Linux,
    # ``worker_start_method``) keep the sweep's own command line
    sweep = psutil.Process(parent)
    return [c.pid for c in sweep.children(recursive=True)
            if "spawn_main" in " ".join(c.cmdline()) or c.cmdline() == sweep.cmdline()]


def test_killed_worker_and_sweep_lose_no_record_and_rerun_runs_only_the_missing(client,
                                                                                 tmp_path):
    over = "run.stretch=" + ",".join(map(str, STRETCHES))
    sweep = subprocess.Popen([sys.executable, "-m", "tibpm.cli.main", "sweep", "free_vibration",
                              "--over", over, "--workers", "2", "--out", str(tmp_path),
                              "--quiet", "--timeout", str(TIMEOUT)],
                             cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    task_dir = tmp_path / "tasks"
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(list(task_dir.glob("*.nc"))) < 2:
            assert sweep.poll() is None, "the sweep ended before a worker could be killed"
            assert time.monotonic() < deadline, "no two records within the timeout"
            time.sleep(0.05)
        before_kill = _valid_records(task_dir)
        workers = _worker_pids(sweep.pid)
        assert len(workers) == 2, workers
        os.kill(workers[0], signal.SIGKILL)          # a worker dies mid-sweep
        time.sleep(0.5)
        os.killpg(sweep.pid, signal.SIGKILL)         # then the sweep itself
        sweep.wait(timeout=20)
    finally:
        _stop(sweep)
    after = _valid_records(task_dir)
    assert {k: v for k, v in after.items() if k in before_kill} == before_kill
    assert 2 <= len(after) < len(STRETCHES), "the sweep finished before it was killed"
    res = run_sweep(client, "free_vibration", [parse_over(over)], out=tmp_path,
                    timeout=TIMEOUT, progress=False)
    assert res.outcome.complete, res.outcome.failed
    assert sorted(res.outcome.skipped) == sorted(after)
    assert sorted(res.outcome.ran) == sorted({f"run_stretch={s}" for s in STRETCHES} - set(after))
    final = _valid_records(task_dir)
    assert {k: final[k] for k in after} == after    # the survivors were not rewritten
    import xarray as xr

    ds = xr.open_dataset(res.path).load()
    assert list(ds.run_stretch.values) == STRETCHES and ds.mean_bond_strain.dims == (
        "run_stretch", "time")
    # each task's initial strain is its stretch (the first sample, before any step)
    np.testing.assert_allclose(ds.mean_bond_strain.values[:, 0], STRETCHES, rtol=1e-9)


# ----------------------------------------------------------------------------- checkpoints
#: attributes and variables that differ between two runs of one sweep (wall times, and how
#: many invocations of the sweep its folder has seen)
CLOCK_ATTRS = {"created", "wall_time_s", "host", "beta_wall_time_s", "sweep_task_wall_time_s",
               "sweep_invocations"}


def _without_clocks(ds):
    ds = ds.drop_vars("wall_time", errors="ignore")
    ds.attrs = {k: v for k, v in ds.attrs.items() if k not in CLOCK_ATTRS}
    return ds


def _log_lines(path: Path) -> list[tuple[int, str]]:
    """(pid, text) of each line of a task's log."""
    import re

    if not path.exists():
        return []
    found = [re.match(r"^\S+ \S+ pid (\d+): (.*)$", line) for line in
             path.read_text().splitlines()]
    return [(int(m.group(1)), m.group(2)) for m in found if m]


def test_killed_worker_task_resumes_from_its_checkpoint(rheometer_sweep, tmp_path):
    """``tibpm sweep --checkpoint-every 8`` (steps) on 2 workers: the worker running the
    longest task (ω = 1 rad/s) is killed (SIGKILL) once that task has written a checkpoint
    inside its frequency; the retry on another worker process resumes from that checkpoint's
    step (the task's log says so) and the joined record is bit-identical to the uninterrupted
    sweep's (``rheometer_sweep``, its tasks run without checkpoints): both run on workers of
    one Taichi thread (the serial path), whose bond sums have a fixed order.

    Planted fault, once: the task's checkpoint left unread on start (every attempt from
    zero); the log had no resumed line and the test failed there."""
    import re

    import xarray as xr

    _, reference, _ = rheometer_sweep
    over = "run.omega=" + ",".join(map(str, OMEGAS))
    sets = [a for key, value in TINY_RHEOMETER for a in ("--set", f"{key}={json.dumps(value)}")]
    errors = tmp_path / "sweep.err"
    with open(errors, "w") as err:
        sweep = subprocess.Popen([sys.executable, "-m", "tibpm.cli.main", "sweep",
                                  "oscillatory_shear", "--over", over, *sets, "--workers", "2",
                                  "--out", str(tmp_path), "--quiet", "--timeout", str(TIMEOUT),
                                  "--checkpoint-every", "8"],
                                 cwd=REPO, stdout=subprocess.DEVNULL, stderr=err,
                                 start_new_session=True)
    name = f"omega={json.dumps(OMEGAS[0])}"
    log = tmp_path / "tasks" / f"{name}.log"
    try:
        deadline = time.monotonic() + 4 * TIMEOUT   # the cluster starts, kernels compile
        while not any("checkpoint written at step" in t for _, t in _log_lines(log)):
            assert sweep.poll() is None, errors.read_text()
            assert time.monotonic() < deadline, "no checkpoint inside a frequency in time"
            time.sleep(0.02)
        killed = _log_lines(log)[-1][0]
        assert (tmp_path / "tasks" / f"{name}.checkpoint.npz").exists()
        assert not (tmp_path / "tasks" / f"{name}.nc").exists(), "the task ended before"
        os.kill(killed, signal.SIGKILL)               # its worker dies mid-task
        rc = sweep.wait(timeout=4 * TIMEOUT)
    finally:
        _stop(sweep)
    assert rc == 0, errors.read_text()
    lines = _log_lines(log)
    written = [int(m.group(1)) for pid, t in lines if pid == killed
               for m in [re.match(r"checkpoint written at step (\d+) ", t)] if m]
    resumed = [(pid, int(m.group(1))) for pid, t in lines
               for m in [re.match(r"resumed from step (\d+) of phase omega = 1\.0", t)] if m]
    assert len(resumed) == 1, lines
    pid, step = resumed[0]
    assert pid != killed and step >= written[-1] > 0, (lines, written)
    assert lines[-1] == (pid, "finished; checkpoint removed")
    assert not list((tmp_path / "tasks").glob("*.checkpoint.npz"))
    ds = xr.load_dataset(tmp_path / "oscillatory_shear_sweep.nc")
    xr.testing.assert_identical(_without_clocks(xr.load_dataset(reference.path)),
                                _without_clocks(ds))


def test_task_checkpoint_resumes_only_its_own_scene(tmp_path):
    """A task starts from zero where its checkpoint is missing, unreadable or of another
    scene (each logged), and resumes from one of its own scene."""
    from tibpm.scenes.checkpoints import SceneCheckpoints
    from tibpm.scenes.loader import load_scene
    from tibpm.study.scene_sweep import task_checkpoint

    scene = load_scene("oscillatory_shear", TINY_RHEOMETER)
    other = load_scene("oscillatory_shear", TINY_RHEOMETER + [("run.periods", 3.0)])
    task = task_checkpoint(tmp_path, "omega=1.0", "8")
    assert task.open(scene).resumed is None
    SceneCheckpoints(Path(task.path), None, other).write({"beta": 1.0, "beta_wall_time": 0.0},
                                                         [{"storage": 2.0}])
    assert task.open(scene).resumed is None
    Path(task.path).write_bytes(b"not a checkpoint")
    assert task.open(scene).resumed is None
    SceneCheckpoints(Path(task.path), None, scene).write({"beta": 1.0, "beta_wall_time": 0.0},
                                                         [{"storage": 2.0}])
    state = task.open(scene).resumed
    assert state["rows"] == [{"storage": 2.0}] and state["step"] is None
    texts = [t for _, t in _log_lines(Path(task.log))]
    assert texts[0] == "started from zero"
    assert texts[1] == "checkpoint omega=1.0.checkpoint.npz is of another scene; started from zero"
    assert texts[2].startswith("checkpoint not used (checkpoint ") and "truncated or corrupt" in texts[2]
    assert texts[3] == ("resumed from the end of a phase (step 0 of the next), 1 row(s) done "
                        "(checkpoint omega=1.0.checkpoint.npz)")


@pytest.mark.parametrize("every, checkpoints, why", [
    ("ten", True, "--checkpoint-every 'ten': expected a positive wall time"),
    ("10min", False, "the oscillatory_shear scene takes no checkpoints yet")])
def test_sweep_checkpoint_option_refused_before_a_cluster(tmp_path, capsys, monkeypatch, every,
                                                          checkpoints, why):
    """A bad interval, or a runner without checkpoints (every packaged one has them: a copy
    of the rheometer's without), stops the sweep with exit 2 before a cluster starts."""
    import dataclasses

    from tibpm.cli.main import main
    from tibpm.scenes import RUNNERS

    if not checkpoints:
        runner = RUNNERS["oscillatory_shear"]
        monkeypatch.setitem(RUNNERS, "oscillatory_shear", dataclasses.replace(
            runner, run_keywords=runner.run_keywords - {"checkpoints"}))
    rc = main(["sweep", "oscillatory_shear", "--over", "run.omega=1,10", "--checkpoint-every",
               every, "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 2 and why in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork is used on Linux only")
def test_workers_are_forked_only_where_taichi_is_not_started(taichi):
    """A process forked after ti.init hangs in its own ti.init: such a process spawns."""
    from tibpm.study.cluster import StudyError, worker_start_method

    assert worker_start_method() == "spawn"          # this process has started Taichi
    with pytest.raises(StudyError, match="start_method = 'fork': unsafe"):
        with connect(None, workers=1, timeout=TIMEOUT, start_method="fork"):
            pass
    fresh = subprocess.run([sys.executable, "-c", "import tibpm.engine; from tibpm.study."
                            "cluster import worker_start_method as w; print(w())"],
                           cwd=REPO, capture_output=True, text=True, timeout=TIMEOUT, check=True)
    assert fresh.stdout.split()[-1] == "fork"        # Taichi imported, not started


def _taichi_started() -> bool:
    from tibpm.runtime import taichi_info

    return bool(taichi_info())


def _blas_threads() -> int:
    """The largest thread count of this process's BLAS/OpenMP pools."""
    import numpy  # noqa: F401  (threadpoolctl sees the libraries loaded)
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    return max(d["num_threads"] for d in threadpool_info())


def _taichi_threads() -> int:
    import taichi as ti

    return int(ti.lang.impl.current_cfg().cpu_max_num_threads)


def test_every_worker_starts_taichi_ahead_of_the_first_task():
    """run_sweep queues a Taichi start pinned to each worker (while the client plans): a task
    submitted after it finds Taichi started on whichever worker runs it, on as many CPU
    threads as the worker has (1; Taichi's default, every core, oversubscribes the machine),
    and BLAS held to as many."""
    from distributed import wait

    from tibpm.study.cluster import start_taichi_on_workers

    with connect(None, workers=2, timeout=TIMEOUT) as c:
        assert not any(c.run(_taichi_started).values())      # fresh workers
        starting = start_taichi_on_workers(c, "cpu")
        later = [c.submit(_taichi_started, pure=False) for _ in range(4)]
        wait(starting + later, timeout=TIMEOUT)
        assert [f.result() for f in starting] == ["x64", "x64"]
        assert all(f.result() for f in later)
        assert all(c.run(_taichi_started).values())
        assert list(c.run(_taichi_threads).values()) == [1, 1]
        # and BLAS: a forked worker inherits this process's pools, started with every core
        assert set(c.run(_blas_threads).values()) == {1}


_COMPILE_AND_DIE = """
import os, sys
import taichi as ti
from tibpm.runtime import init_taichi
init_taichi("cpu")
ti.field(ti.f64, 4).fill(1.0)                  # one kernel compiled
if sys.argv[1] == "teardown":
    from tibpm.study.worker import dask_teardown
    dask_teardown()
os._exit(0)                                    # as a worker that the cluster terminates
"""


@pytest.mark.parametrize("teardown", [True, False])
def test_a_closing_worker_writes_its_kernels_to_the_offline_cache(tmp_path, teardown):
    """Taichi writes its offline cache only when it stops; a worker process the cluster
    terminates never stops it, so each sweep's workers compiled every kernel again (about
    1 s each). The preload's teardown stops Taichi: the cache holds the kernel."""
    cache = tmp_path / "ticache"
    subprocess.run([sys.executable, "-c", _COMPILE_AND_DIE, "teardown" if teardown else "-"],
                   cwd=REPO, env={**os.environ, "TI_OFFLINE_CACHE_FILE_PATH": str(cache)},
                   capture_output=True, timeout=TIMEOUT, check=True)
    written = list(cache.glob("*.tic")) if cache.exists() else []
    assert bool(written) == teardown


# ----------------------------------------------------------------------------- scheduler
def _dask(*args) -> subprocess.Popen:
    """``dask ARGS`` (the command of this Python's environment) in its own process group."""
    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    return subprocess.Popen([dask, *args], cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.fixture
def scheduler():
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard")]
    try:
        yield address, procs
    finally:
        for p in reversed(procs):
            _stop(p)


def test_sweep_against_a_separately_started_scheduler(scheduler, tmp_path, capsys,
                                                     monkeypatch):
    import xarray as xr

    from tibpm.cli.main import main

    scheduler, procs = scheduler
    # no worker yet: a clear error once the (shortened) wait is over
    monkeypatch.setattr("tibpm.study.cluster.CONNECT_TIMEOUT_S", 5.0)
    argv = ["sweep", "free_vibration", "--over", "run.stretch=0.01,0.02", "--scheduler",
            scheduler, "--out", str(tmp_path), "--timeout", str(TIMEOUT)]
    assert main(argv) == 2
    assert f"--scheduler {scheduler}: no worker joined within 5 s" in capsys.readouterr().err
    monkeypatch.setattr("tibpm.study.cluster.CONNECT_TIMEOUT_S", TIMEOUT)
    procs.append(_dask("worker", scheduler, "--nthreads", "1", "--nworkers", "1",
                       "--no-dashboard"))
    rc = main(argv)
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert f"scheduler {scheduler}: 1 worker(s)" in cap.err
    assert "sweep: 2/2 done" in cap.err
    ds = xr.open_dataset(tmp_path / "free_vibration_sweep.nc").load()
    np.testing.assert_allclose(ds.mean_bond_strain.values[:, 0], [0.01, 0.02], rtol=1e-9)


def test_unreachable_scheduler_is_a_clear_error(tmp_path, capsys, monkeypatch):
    from tibpm.cli.main import main

    monkeypatch.setattr("tibpm.study.cluster.CONNECT_TIMEOUT_S", 3.0)
    address = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    rc = main(["sweep", "free_vibration", "--over", "run.stretch=0.01", "--scheduler", address,
               "--out", str(tmp_path)])
    assert rc == 2 and f"--scheduler {address}: no scheduler answered" in capsys.readouterr().err
    assert time.perf_counter() - t0 < 20


# ----------------------------------------------------------------------------- calibrate
def test_batch_calibrate_one_parameter_file_and_row_per_file(client, tmp_path, capsys):
    import csv

    from tibpm.analysis import viscoelastic as ve
    from tibpm.cli.calibrate import main as calibrate_main
    from tibpm.io.paramfile import read_param_file, read_params
    from tibpm.cli.calibrate_batch import run_batch

    w = np.geomspace(0.6, 632.4, 16)
    files = []
    for name, law, params in (("m1", "maxwell", ve.MATERIAL_1),
                              ("b1", "burgers", {"mu_m": 1.325e5, "mu_k": 1.55e4,
                                                 "k_m": 1.36e4, "k_k": 3.24e4})):
        gp, gpp = ve.moduli(law, params, w)
        p = tmp_path / f"{name}.csv"
        p.write_text("omega [rad/s], G' [Pa], G'' [Pa]\n"
                     + "".join(f"{float(a)!r}, {float(b)!r}, {float(c)!r}\n"
                             for a, b, c in zip(w, gp, gpp)))
        files.append(str(p))
    fit = ["--law", "maxwell", "--arms", "2", "--beta", "0.5"]
    outcome, rows, table = run_batch(client, files, fit, tmp_path / "cal", timeout=TIMEOUT,
                                     progress=False)
    assert outcome.complete, outcome.failed
    assert [r["file"] for r in rows] == files
    with open(table) as fh:
        assert [r["file"] for r in csv.DictReader(fh)] == files
    for f in files:
        single = tmp_path / (Path(f).stem + "_single.toml")
        assert calibrate_main([f, *fit, "--out", str(single)]) == 0
        batch = tmp_path / "cal" / (Path(f).stem + ".toml")
        assert read_params(batch) == read_params(single)
        assert read_param_file(batch)[2]["source"] == os.path.abspath(f)
    # the Burgers data are two Maxwell arms exactly: the 2-arm fit is exact
    assert rows[1]["rmsd_pct"] < 1e-4
    again = run_batch(client, files, fit, tmp_path / "cal", timeout=TIMEOUT, progress=False)[0]
    assert again.ran == [] and sorted(again.skipped) == ["b1", "m1"]
    capsys.readouterr()


def test_batch_calibrate_keeps_each_files_warnings(client, tmp_path, capsys, monkeypatch):
    """A file with every point at one frequency: the worker's warning reaches the batch's
    terminal and the file's summary (it was lost on the worker before)."""
    import contextlib

    from tibpm.analysis import viscoelastic as ve
    from tibpm.cli import calibrate_batch
    from tibpm.cli.main import main
    from tibpm.study.batch_calibrate import saved_summary

    w = np.full(5, 10.0)
    gp, gpp = ve.moduli("maxwell", ve.MATERIAL_1, w)
    files = []
    for name, (a, b) in (("one_w", (gp, gpp)), ("m1", ve.moduli("maxwell", ve.MATERIAL_1,
                                                                np.geomspace(0.6, 600, 12)))):
        path = tmp_path / f"{name}.csv"
        omega = w if name == "one_w" else np.geomspace(0.6, 600, 12)
        np.savetxt(path, np.c_[omega, a, b], delimiter=",",
                   header="omega [rad/s],G' [Pa],G'' [Pa]", comments="")
        files.append(str(path))
    monkeypatch.setattr(calibrate_batch, "connect",
                        lambda *a, **k: contextlib.nullcontext(client))
    out = tmp_path / "cal"
    assert main(["calibrate", *files, "--law", "maxwell", "--arms", "1", "--beta", "0.5",
                 "--out-dir", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert f"{files[0]}: all 5 points are at one frequency" in err, err
    assert "m1.csv" not in err
    assert any("at one frequency" in line for line in saved_summary(out, "one_w")["warnings"])
