"""A scene sweep (``tibpm sweep``): one scene run for every combination of swept keys, as
dask tasks, and their records joined into one.

Each ``--over KEY=V1,V2,...`` is an axis. A key whose scene value is a list (``run.omega``)
and whose swept values are single numbers is *split*: each task runs one value ``[v]`` and the
records are joined back along the record's own dimension of that name (``omega``). Any other
key becomes a new dimension of the joined record, named after the key with ``.`` → ``_``
(``packing_radius``); its coordinate holds the values (numbers, or their text).

When every split key is one the runner's ``shared_setup`` does not depend on (its
``shared_across``, :class:`~tibpm.scenes.runner.SceneRunner`; the rheometer's β does not depend on ``run.omega``), that setup runs once
per distinct remaining scene, as a task of its own, and its result goes to every task. A runner
whose runs need the setup only for their record (a ``measure(scene, cache)`` beside ``run(...,
measured=)``; the rheometer's frequencies need no β) has each combination run as two tasks: its
measurement, which starts at once, beside the setup, and its record, which joins the two.

The output directory holds ``tasks/TASK.nc`` (one record per task, written on the client as it
arrives), ``setup/HASH.json`` (the shared setups) and ``SCENE_sweep.nc`` (the joined record,
written once every task is done). A sweep run again skips every task whose record exists, ran
the same scene (its ``scene_toml`` attribute) and says ``status = "complete"``. With
``checkpoint_every`` a task also checkpoints into ``tasks/TASK.checkpoint.npz`` and logs to
``tasks/TASK.log`` (:class:`~tibpm.study.worker.TaskCheckpoint`): retried on another worker
after its own died, or run again, it resumes from its checkpoint.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import itertools
import json
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tibpm.scenes import RUNNERS
from tibpm.scenes.loader import Scene, SceneError, load_scene, parse_override
from tibpm.study.cluster import Outcome, StudyError, Task, run_tasks, start_taichi_on_workers, \
    write_bytes
from tibpm.study.worker import TaskCheckpoint, local_file_locks, measure_scene, measure_setup, \
    run_scene, warm_reader

SEED_KEY = "packing.seed"   # the ensemble's key (its dimension: ensembles.SEED_DIM)
MAX_NAME = 120   # characters of a task's file name before it is shortened with a hash


# ----------------------------------------------------------------------------- the plan
@dataclass
class SweepAxis:
    """One ``--over``: the scene key, its values, whether it is split along the record's own
    dimension, and the dimension's name in the joined record."""

    key: str
    values: list
    split: bool
    dim: str


@dataclass
class SweepTask:
    """One combination: its name (file stem and dask key), the overrides, the coordinate of
    each axis, and the validated scene."""

    name: str
    overrides: list
    coords: dict
    scene: Scene
    setup: str | None = None      # hash of the shared setup it needs, if any


@dataclass
class SweepResult:
    """Where the joined record went (None while tasks are missing) and what ran."""

    path: Path | None
    outcome: Outcome
    tasks: list = field(default_factory=list)


def _split_values(raw: str) -> list[str]:
    """Split at the commas outside brackets and quotes: ``[4,4,5],[4,4,6]`` → 2 items."""
    items, depth, quote, cur = [], 0, None, ""
    for ch in raw:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        cur += ch
    items.append(cur)
    return [i.strip() for i in items]


def parse_over(text: str) -> tuple[str, list]:
    """``section.key=v1,v2,...`` (TOML values; a bare word is a string) → (key, values)."""
    if "=" not in text:
        raise SceneError(f"--over {text!r}: expected section.key=value1,value2,...")
    key, values = parse_override(text.replace("=", "=[", 1) + "]")
    if isinstance(values, str):  # not one TOML array (bare words): read each value alone
        values = [parse_override(f"{key}={item}")[1]
                  for item in _split_values(text.split("=", 1)[1])]
    if not values or any(v == "" for v in values):
        raise SceneError(f"--over {text!r}: expected one or more values after '='")
    if len(set(map(json.dumps, values))) != len(values):
        raise SceneError(f"--over {text!r}: a value is given twice")
    return key, values


def _value_text(v) -> str:
    return v if isinstance(v, str) else json.dumps(v, separators=(",", ":"))


def _task_name(coords: dict) -> str:
    name = "__".join(f"{dim}={_value_text(v)}" for dim, v in coords.items()) or "scene"
    name = re.sub(r"[^A-Za-z0-9._=+,-]", "_", name)
    if len(name) > MAX_NAME:
        name = name[:MAX_NAME - 11] + "-" + hashlib.sha1(name.encode()).hexdigest()[:10]
    return name


def _setup_hash(scene: Scene, split_keys) -> str:
    """Hash of the scene with the split keys blanked: tasks that differ only in them share
    one setup."""
    blank = copy.deepcopy(scene)
    for key in split_keys:
        section, name = key.split(".")
        blank.sections[section][name] = "<split>"
    return hashlib.sha1(blank.to_toml().encode()).hexdigest()[:16]


def seed_axis(scene_name: str, overrides=(), seeds: int | None = None):
    """(overrides without a ``packing.seed`` list, the ``packing.seed`` over or None): the
    ensemble of a sweep, from ``seeds`` (N seeds from the scene's ``packing.seed``, default 0,
    on) or a list given as ``packing.seed`` among the overrides."""
    kept, listed = [], None
    for item in overrides:
        key, value = parse_override(item) if isinstance(item, str) else item
        if key == SEED_KEY and isinstance(value, list):
            listed = value
        else:
            kept.append(item)
    if seeds is not None and listed is not None:
        raise SceneError(f"--seeds {seeds} with {SEED_KEY} = {listed}: give one of the two")
    if seeds is not None:
        if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 2:
            raise SceneError(f"--seeds {seeds}: expected a whole number of at least 2 (an "
                             "interval needs two seeds)")
        first = load_scene(scene_name, kept)["packing"].get("seed", 0)
        listed = list(range(first, first + seeds))
    return kept, (None if listed is None else (SEED_KEY, listed))


def plan_sweep(scene_name: str, overrides=(), overs=(), seeds: int | None = None
               ) -> tuple[Scene, list, list]:
    """(base scene, axes, tasks) of a sweep; every task's scene is validated here, before
    anything is submitted. overs: ``(key, values)`` pairs or ``key=v1,v2`` strings; seeds:
    an ensemble of that many seeds, the last axis (so does a ``packing.seed`` list among
    the overrides; :func:`seed_axis`)."""
    overrides, seed_over = seed_axis(scene_name, overrides, seeds)
    overs = list(overs) + ([seed_over] if seed_over else [])
    if not overs:
        raise SceneError("nothing to sweep: give --over SECTION.KEY=V1,V2,... or --seeds N")
    base = load_scene(scene_name, overrides)
    axes = []
    for over in overs:
        key, values = parse_over(over) if isinstance(over, str) else over
        if key.count(".") != 1:
            raise SceneError(f"--over {key}: expected section.key")
        if any(a.key == key for a in axes):
            raise SceneError(f"--over {key}: the key is swept twice")
        section, name = key.split(".")
        current = base.sections.get(section, {}).get(name)
        split = isinstance(current, list) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        axes.append(SweepAxis(key, list(values), split, name if split else key.replace(".", "_")))
    tasks = []
    for combo in itertools.product(*[a.values for a in axes]):
        sets = [(a.key, [v] if a.split else v) for a, v in zip(axes, combo)]
        try:
            scene = load_scene(scene_name, overrides + sets)
        except SceneError as exc:
            where = ", ".join(f"{a.key}={_value_text(v)}" for a, v in zip(axes, combo))
            raise SceneError(f"the task {where}: {exc}") from None
        coords = {a.dim: v for a, v in zip(axes, combo)}
        tasks.append(SweepTask(_task_name(coords), sets, coords, scene))
    _plan_setups(axes, tasks)
    return base, axes, tasks


def _plan_setups(axes, tasks):
    """Give each task the hash of its shared setup, where the runner has one that does not
    depend on the split keys and at least two tasks share it."""
    split_keys = [a.key for a in axes if a.split]
    if not tasks or not split_keys:
        return
    runner = RUNNERS[tasks[0].scene.runner]
    if runner.shared_setup is None or not set(split_keys) <= set(runner.shared_across):
        return
    groups: dict[str, list] = {}
    for t in tasks:
        groups.setdefault(_setup_hash(t.scene, split_keys), []).append(t)
    for h, members in groups.items():
        if len(members) > 1:
            for t in members:
                t.setup = h


# ----------------------------------------------------------------------------- records
def record_is_valid(path: Path, scene: Scene) -> bool:
    """True when ``path`` is a readable record of exactly ``scene`` that finished."""
    import xarray as xr

    if not path.is_file():
        return False
    try:
        with xr.open_dataset(path) as ds:
            attrs = dict(ds.attrs)
    except (OSError, ValueError):
        return False
    return (attrs.get("scene_toml") == scene.to_toml()
            and attrs.get("status", "complete") == "complete")


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def join_records(axes: list, tasks: list, paths: dict):
    """One Dataset from the task records: a dimension per axis (split axes along the record's
    own dimension), in the order the values were given; its ``sweep_task_wall_time_s`` is
    Σ of the task records' own ``wall_time_s`` (s: the runs' time, whichever invocation made
    them; workers in parallel: more than the sweep's wall time)."""
    import xarray as xr

    wall = []

    def one(task):
        with xr.open_dataset(paths[task.name]) as ds:
            ds = ds.load()
        wall.append(float(ds.attrs.get("wall_time_s", 0.0)))
        new = {}
        for a in axes:
            if a.split and a.dim not in ds.dims:
                raise StudyError(f"--over {a.key}: the {task.scene.runner} record has no "
                                 f"dimension {a.dim!r} to join along")
            if not a.split:
                v = task.coords[a.dim]
                new[a.dim] = [v if isinstance(v, (int, float)) and not isinstance(v, bool)
                              else _value_text(v)]
        ds = ds.expand_dims(new)
        for a in axes:
            if not a.split:
                ds[a.dim].attrs.update(long_name=f"swept scene key {a.key}",
                                       units=_unit(a, task.scene.runner))
        return ds

    shape = [len(a.values) for a in axes]
    flat = [one(t) for t in tasks]
    nested = np.empty(shape, dtype=object) if axes else None
    if not axes:
        flat[0].attrs["sweep_task_wall_time_s"] = sum(wall)
        return flat[0]
    for idx, ds in zip(itertools.product(*[range(n) for n in shape]), flat):
        nested[idx] = ds
    kwargs = dict(concat_dim=[a.dim for a in axes], coords="minimal", join="outer",
                  combine_attrs="drop_conflicts")
    try:
        ds = xr.combine_nested(nested.tolist(), data_vars="minimal", compat="equals", **kwargs)
    except (ValueError, xr.MergeError):
        # a variable without the split dimension differs between tasks: give it the dimension
        ds = xr.combine_nested(nested.tolist(), data_vars="all", compat="equals", **kwargs)
    ds = ds.transpose(*[a.dim for a in axes], ...)
    ds.attrs["sweep_task_wall_time_s"] = sum(wall)
    return ds


def _unit(axis: SweepAxis, runner: str) -> str:
    """The swept key's unit from the scene schema ("1" when it has none)."""
    from tibpm.scenes.loader import COMMON_SCHEMA

    section, name = axis.key.split(".")
    schema = RUNNERS[runner].run_schema if section == "run" else \
        COMMON_SCHEMA.get(section, {})
    spec = schema.get(name)
    return (spec.unit or "1") if spec is not None else "1"


# ----------------------------------------------------------------------------- the sweep
def by_cost(tasks: list) -> list:
    """``tasks`` dearest first where the runner estimates costs (its ``task_cost(scene)``),
    else as given: started in that order, two workers end closer together (the longest task
    is not the last to start). The record joins them in the plan's order whatever this is."""
    costs = [RUNNERS[t.scene.runner].task_cost for t in tasks]
    if not all(costs):
        return list(tasks)
    try:
        values = [c(t.scene) for c, t in zip(costs, tasks)]
    except Exception:   # an estimate that fails must not stop the sweep: the plan's order
        return list(tasks)
    order = sorted(range(len(tasks)), key=lambda k: -values[k])
    return [tasks[k] for k in order]


def check_checkpoints(tasks: list, checkpoint_every: str | None):
    """Refuse (SceneError) an interval that does not parse, or a scene whose runner takes no
    checkpoints."""
    if checkpoint_every is None:
        return
    from tibpm.scenes.checkpoints import Interval

    Interval.parse(checkpoint_every)
    for runner in {t.scene.runner for t in tasks}:
        if "checkpoints" not in RUNNERS[runner].run_keywords:
            raise SceneError(f"--checkpoint-every {checkpoint_every}: the {runner} scene takes "
                             "no checkpoints yet")


def task_checkpoint(task_dir: Path, name: str, every: str) -> TaskCheckpoint:
    """The checkpoint ``TASK_DIR/NAME.checkpoint.npz`` (absolute) and log ``NAME.log`` of a
    task."""
    task_dir = Path(task_dir).resolve()
    return TaskCheckpoint(str(task_dir / f"{name}.checkpoint.npz"), every,
                          str(task_dir / f"{name}.log"))


def sweep_tasks(tasks: list, out: Path, arch: str, checkpoint_every: str | None = None
                ) -> list[Task]:
    """The cluster tasks of a sweep: its shared setups first, then one per combination (two,
    its measurement and its record, for a runner with ``measure``, unless checkpointed:
    ``checkpoint_every``, the interval of :class:`~tibpm.scenes.checkpoints.Interval`; each
    combination then runs whole in one task that checkpoints into ``OUT/tasks/`` and, run
    again, resumes from there); the progress line counts the combinations (a setup is part of
    none)."""
    setup_dir, task_dir = out / "setup", out / "tasks"
    jobs, seen = [], set()
    for t in tasks:
        if t.setup is None or t.setup in seen:
            continue
        seen.add(t.setup)
        path, ident = setup_dir / f"{t.setup}.json", t.setup

        def exists(path=path, ident=ident):
            data = _read_json(path)
            return isinstance(data, dict) and data.get("setup") == ident and "shared" in data

        def save(result, path=path, ident=ident):
            write_bytes(path, json.dumps({"setup": ident, "shared": result}).encode())
            return result

        jobs.append(Task(f"setup-{t.setup}", measure_setup, (t.scene, arch), (), exists, save,
                         lambda path=path: _read_json(path)["shared"], priority=10, unit=None))
    for t in by_cost(tasks):
        path = task_dir / f"{t.name}.nc"
        done = lambda path=path, scene=t.scene: record_is_valid(path, scene)  # noqa: E731
        needs = (f"setup-{t.setup}",) if t.setup else ()
        fn = run_scene
        if checkpoint_every is not None:
            fn = functools.partial(run_scene,
                                   checkpoint=task_checkpoint(task_dir, t.name, checkpoint_every))
        elif needs and RUNNERS[t.scene.runner].measure is not None:
            # the measurement needs no setup: it starts at once; the record waits for both
            jobs.append(Task(f"measure-{t.name}", measure_scene, (t.scene, arch), (), done,
                             unit=t.name))
            needs += (f"measure-{t.name}",)
        jobs.append(Task(t.name, fn, (t.scene, arch), needs, done,
                         lambda data, path=path: str(write_bytes(path, data)), priority=5))
    return jobs


def with_ensemble(ds, axes: list):
    """``ds`` with the mean and 95 % interval over the seeds of every float variable
    (:func:`tibpm.analysis.ensembles.add_ensemble_statistics`) when ``packing.seed`` is an
    axis."""
    from tibpm.analysis.ensembles import add_ensemble_statistics

    seed = [a for a in axes if a.key == SEED_KEY]
    return add_ensemble_statistics(ds, seed[0].dim) if seed else ds


WALL_LOG = "sweep_wall_time.json"   # in the output folder: each sweep's invocations so far


def _sweep_id(base: Scene, axes: list) -> str:
    """The identity of a sweep (its base scene and its axes) in :data:`WALL_LOG`."""
    text = base.to_toml() + json.dumps([(a.key, a.values) for a in axes])
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def log_wall_time(out: Path, sweep: str, seconds: float) -> dict:
    """Add one invocation of ``sweep`` that took ``seconds`` to the output folder's
    :data:`WALL_LOG`; return its entry ``{"invocations": n, "wall_time_s": total}``."""
    path = out / WALL_LOG
    log = _read_json(path)
    log = log if isinstance(log, dict) else {}
    entry = log.get(sweep) if isinstance(log.get(sweep), dict) else {}
    entry = {"invocations": int(entry.get("invocations", 0)) + 1,
             "wall_time_s": float(entry.get("wall_time_s", 0.0)) + float(seconds)}
    log[sweep] = entry
    try:
        write_bytes(path, json.dumps(log, indent=1).encode())
    except OSError:   # the log is a convenience: a folder that takes no file keeps no log
        pass
    return entry


def run_sweep(client, scene_name: str, overs, overrides=(), out="out", arch: str = "cpu",
              retries: int = 2, timeout: float | None = None, progress: bool = True,
              stream=None, seeds: int | None = None, t_start: float | None = None,
              checkpoint_every: str | None = None, plan=None) -> SweepResult:
    """Plan, run and join a sweep on ``client``; return a :class:`SweepResult`. seeds: an
    ensemble of that many packings (:func:`plan_sweep`). t_start: ``time.perf_counter()`` when
    the command started (its cluster's start counts), default now. checkpoint_every: each task
    checkpoints at this interval (``10min``, ``500`` steps, ``0.5s`` simulated) into
    ``OUT/tasks/TASK.checkpoint.npz`` and logs to ``OUT/tasks/TASK.log``; a task retried after
    its worker died (or run again by a later sweep) resumes from its checkpoint. plan: what
    :func:`plan_sweep` gave for these arguments, if the caller has it (not planned again).

    The joined record's ``wall_time_s`` is the sweep's: this invocation's, from ``t_start``,
    plus every earlier invocation of the same sweep in this folder that ended (finished,
    failed or interrupted; :data:`WALL_LOG`), ``sweep_invocations`` how many, and
    ``sweep_task_wall_time_s`` the task records' own wall times summed."""
    from tibpm.io.record import write_record

    t0 = time.perf_counter() if t_start is None else t_start
    out = Path(out)
    starting = start_taichi_on_workers(client, arch)   # while the plan is made
    base, axes, tasks = plan or plan_sweep(scene_name, overrides, overs, seeds)
    check_checkpoints(tasks, checkpoint_every)
    sweep, logged = _sweep_id(base, axes), None
    try:
        with local_file_locks():
            outcome = run_tasks(client, sweep_tasks(tasks, out, arch, checkpoint_every), retries=retries,
                                timeout=timeout, progress=progress, label="sweep",
                                stream=stream, started=warm_reader)
            client.cancel(starting)
            if not outcome.complete:
                return SweepResult(None, outcome, tasks)
            paths = {t.name: out / "tasks" / f"{t.name}.nc" for t in tasks}
            ds = join_records(axes, tasks, paths)
            ds = with_ensemble(ds, axes)
            logged = log_wall_time(out, sweep, time.perf_counter() - t0)
            ds.attrs.update(
                title=f"tibpm {base.runner} sweep", status="complete",
                scene_toml=base.to_toml(), sweep_over=json.dumps({a.key: a.values for a in axes}),
                sweep_dimensions=json.dumps({a.dim: a.key for a in axes}),
                sweep_tasks=len(tasks), wall_time_s=logged["wall_time_s"],
                sweep_invocations=logged["invocations"])
            path = write_record(ds, out / f"{base.runner}_sweep.nc")
    finally:
        if logged is None:   # failed or interrupted: its time still counts for the next one
            log_wall_time(out, sweep, time.perf_counter() - t0)
    return SweepResult(path, outcome, tasks)
