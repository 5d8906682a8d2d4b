"""Scene checkpoints: ``tibpm scene run … --checkpoint-every INTERVAL`` writes
``OUT/NAME.checkpoint.npz`` once the interval has passed, at the end of a phase of the run (the
β run, each frequency) or inside one after a batch of steps (:meth:`SceneCheckpoints.
run_batches`: the Simulation's state with the series gathered so far), and ``tibpm scene resume
OUT/NAME.checkpoint.npz`` goes on from there to the record an uninterrupted run writes.
SIGTERM and Ctrl-C (:func:`stop_on_signals`) write one at the next batch or phase boundary and
stop the run (:class:`StopRequested`).

INTERVAL: ``10min`` or ``2h`` (wall time), ``500`` (time steps), ``0.5s`` (simulated seconds).
A checkpoint is the engine's format (:mod:`tibpm.engine.checkpoint`: ``meta`` with the format
version, tibpm and Taichi versions; inside a phase the Simulation's checkpoint with the scene's
meta as its ``extra``) holding the scene's TOML, name and source, the phase reached (the β run's
result, the frequencies done; ``within``: the phase under way and its start step) and the rows
gathered so far (their arrays as ``extra/row.N.KEY``, the phase's series as
``extra/within.NAME``). It is removed when the complete record is written.
"""

from __future__ import annotations

import json
import re
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tibpm.scenes.schema import SceneError

_INTERVAL = re.compile(r"^\s*(\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*(min|h|s|)\s*$")


@dataclass(frozen=True)
class Interval:
    """How often to checkpoint: ``amount`` of ``unit`` ("wall_s", "steps" or "sim_s")."""

    amount: float
    unit: str

    @classmethod
    def parse(cls, text: str) -> "Interval":
        """``10min``, ``2h`` (wall time), ``500`` (steps), ``0.5s`` (simulated seconds)."""
        match = _INTERVAL.match(str(text))
        if not match or float(match.group(1)) <= 0:
            raise SceneError(f"--checkpoint-every {text!r}: expected a positive wall time "
                             "(10min, 2h), a number of steps (500) or simulated seconds (0.5s)")
        value, unit = float(match.group(1)), match.group(2)
        if unit == "min":
            return cls(60.0 * value, "wall_s")
        if unit == "h":
            return cls(3600.0 * value, "wall_s")
        if unit == "s":
            return cls(value, "sim_s")
        if value != int(value):
            raise SceneError(f"--checkpoint-every {text!r}: a number of steps is a whole number")
        return cls(value, "steps")


def checkpoint_path(out_dir, scene) -> Path:
    """``OUT/NAME.checkpoint.npz``, beside the record ``OUT/NAME.nc``."""
    return Path(out_dir) / f"{scene.name}.checkpoint.npz"


#: steps per batch between the checks of a checkpointed phase (rounded to whole sample
#: intervals), unless a step interval asks for fewer
BATCH_STEPS = 1000
#: exit codes of a run stopped by a signal after its checkpoint was written
SIGNAL_EXIT = {"SIGINT": 130, "SIGTERM": 143}


class StopRequested(KeyboardInterrupt):
    """A run stopped on SIGTERM or Ctrl-C (SIGINT) at a phase boundary or step batch, after
    its checkpoint was written (``checkpoint``: its path; ``signal_name``)."""

    def __init__(self, signal_name: str, checkpoint: Path):
        super().__init__(f"{signal_name} (checkpoint {checkpoint})")
        self.signal_name, self.checkpoint = signal_name, checkpoint


def aligned_check_every(every: int, check_every: int = 50) -> int:
    """The stability-check interval (steps) of a checkpointable run sampled ``every`` steps:
    ``check_every`` rounded to whole sample intervals, so that every launch of ``sim.run``
    starts at a sample and a run in batches of samples launches as one run does."""
    return every * max(1, check_every // every)


@dataclass
class SceneCheckpoints:
    """The checkpoints of one scene run: ``phase_done`` after each phase and ``run_batches``
    inside a long one write one when the interval has passed (``every``; None: only on a stop
    signal); ``resumed`` is the state a resumed run starts from (None: from zero)."""

    path: Path
    every: Interval | None
    scene: object
    resumed: dict | None = None
    #: the signal asking the run to stop at its next checkpoint ("SIGTERM", "SIGINT"), or None
    stop_signal: str | None = None
    #: called with one line of text after each checkpoint written and at the run's end (a
    #: sweep task's log), or None
    note: object = None
    _since: dict = field(default_factory=lambda: {"wall_s": time.perf_counter(), "steps": 0,
                                                   "sim_s": 0.0})
    _current: tuple = ({}, [])

    def _due(self, steps: int, sim_time: float) -> bool:
        since = self._since
        since["steps"] += int(steps)
        since["sim_s"] += float(sim_time)
        if self.every is None:
            return False
        done = {"wall_s": time.perf_counter() - since["wall_s"], "steps": since["steps"],
                "sim_s": since["sim_s"]}[self.every.unit]
        return done >= self.every.amount

    def _written(self):
        self._since = {"wall_s": time.perf_counter(), "steps": 0, "sim_s": 0.0}
        if self.stop_signal is not None:
            raise StopRequested(self.stop_signal, self.path)

    def phase_done(self, phase: dict, rows: list, steps: int = 0, sim_time: float = 0.0):
        """After a phase: ``phase`` (JSON-able: what is done), ``rows`` (dicts of numbers and
        arrays), the phase's steps and simulated time (s) when :meth:`run_batches` did not
        count them. Writes a checkpoint when due or asked to stop (then raises
        :class:`StopRequested`)."""
        self._current = (phase, rows)
        if self._due(steps, sim_time) or self.stop_signal is not None:
            self.write(phase, rows)
            self._written()

    def run_batches(self, sim, n_steps: int, every: int, on_sample, samples: dict, key,
                    dt_estimate=None):
        """``sim.run(n_steps, every, on_sample)`` in batches of whole sample intervals, with a
        checkpoint of the simulation and ``samples`` (``{name: list}``, the series gathered so
        far, appended to by ``on_sample``) after a batch when due or asked to stop. ``key``
        (JSON-able) names the phase; a resumed checkpoint taken inside the phase of this key
        restores ``sim`` and ``samples`` and the run goes on from its step (the simulation
        must have been set up as at the phase's start).

        A batch is a whole number of sample intervals (at least :data:`BATCH_STEPS` steps, or
        the step interval) and the stability checks are at samples (:func:`aligned_check_every`):
        the step launches then start at the same steps as in one ``sim.run(n_steps, every,
        on_sample, aligned_check_every(every))`` (a launch's time is its start time plus k Δt),
        so the batched run, and one resumed from any batch, is bit-identical to it on the
        serial path. A checkpoint is thus at most one interval and one batch late. The
        kinetic-energy growth check goes on with its reference from batch to batch (and in
        the checkpoint), as in one run."""
        from tibpm.engine.checkpoint import CheckpointError

        start, ke_ref = sim.step_count, None
        within = (self.resumed or {}).get("within")
        if within is not None and within["key"] == key:
            start = within["start"]   # the step this phase began at
            ke_ref = within.get("ke_reference")
            try:
                sim.restore(self.resumed["source_path"])
            except CheckpointError as exc:
                raise SceneError(str(exc)) from None
            for name, values in samples.items():
                values[:] = list(within["samples"][name])
            self.resumed["within"] = None
        target = (int(self.every.amount) if self.every is not None and self.every.unit == "steps"
                  else BATCH_STEPS)
        batch = every * max(1, target // every)
        check_every = aligned_check_every(every)
        end = start + n_steps
        while sim.step_count < end:
            chunk = min(batch, end - sim.step_count)
            t0 = sim.time
            ke_ref = sim.run(chunk, every, on_sample, check_every, dt_estimate=dt_estimate,
                             ke_reference=ke_ref)
            due = self._due(chunk, sim.time - t0) or self.stop_signal is not None
            if due and sim.step_count < end:   # at the end: the phase's own checkpoint
                phase, rows = self._current
                self.write(phase, rows, sim, {"key": key, "start": start,
                                              "ke_reference": ke_ref}, samples)
                self._written()

    def write(self, phase: dict, rows: list, sim=None, within: dict | None = None,
              samples: dict | None = None) -> Path:
        """Write the checkpoint: the scene, ``phase``, ``rows``; with ``sim`` (inside a phase)
        also the simulation's whole state (:func:`tibpm.engine.checkpoint.save`), ``within``
        (JSON-able) and ``samples`` (``{name: list}``) of the phase under way."""
        from tibpm.engine.checkpoint import FORMAT, FORMAT_VERSION, write_atomically
        from tibpm.runtime import taichi_info

        import tibpm

        scalars, arrays = [], {}
        for n, row in enumerate(rows):
            kept = {}
            for key, value in row.items():
                if isinstance(value, np.ndarray):
                    arrays[f"row.{n}.{key}"] = value
                else:
                    kept[key] = value.item() if isinstance(value, np.generic) else value
            scalars.append(kept)
        meta = {"kind": "scene", "runner": self.scene.runner, "scene_name": self.scene.name,
                "scene_source": str(self.scene.source), "scene_toml": self.scene.to_toml(),
                "phase": phase, "rows": scalars}
        if sim is not None:
            meta["within"] = {**within, "samples": sorted(samples)}
            arrays.update({f"within.{name}": np.asarray(values)
                           for name, values in samples.items()})
            path = sim.save(self.path, extra=meta, arrays=arrays)
        else:
            meta.update(format=FORMAT, format_version=FORMAT_VERSION,
                        tibpm_version=tibpm.__version__,
                        taichi_version=taichi_info().get("taichi_version", ""))
            path = write_atomically(self.path, {"meta": np.array(json.dumps(meta)),
                                                **{f"extra/{k}": v for k, v in arrays.items()}})
        if self.note is not None:
            where = (f"step {sim.step_count} of phase {phase_text(within['key'])}"
                     if sim is not None else "the end of a phase")
            self.note(f"checkpoint written at {where}, {len(rows)} row(s) done")
        return path

    def finished(self):
        """The complete record is written: the checkpoint is of no more use."""
        self.path.unlink(missing_ok=True)
        if self.note is not None:
            self.note("finished; checkpoint removed")


def phase_text(key) -> str:
    """A phase's key as text: ``omega = 30.0``, ``phase = hold``."""
    return ", ".join(f"{k} = {v}" for k, v in key.items()) if isinstance(key, dict) else str(key)


def phase_runner(checkpoints: SceneCheckpoints | None, rows: dict, snaps=None):
    """``run(name, sim, n_steps, every, on_sample, dt_estimate)`` for a scene of phases run in
    order (compression, hold): ``sim.run`` without ``checkpoints``; with them in checkpointed
    batches (:meth:`SceneCheckpoints.run_batches`) whose series are the lists of ``rows``
    (``{name: list}``) and of the snapshots ``snaps`` (a :class:`tibpm.scenes.cup.Snapshots`)
    so far. Resumed, the phases before the checkpoint's are skipped (the restore sets the
    state the later phase's setup would have set)."""
    samples = {f"row.{k}": v for k, v in rows.items()}
    if snaps is not None:
        samples.update({f"snap.{k}": getattr(snaps, k)
                        for k in ("wanted", "time", "position", "velocity", "files")})
    within = ((checkpoints.resumed or {}).get("within") if checkpoints is not None else None)
    skipping = [within["key"]["phase"]] if within is not None else []

    def run(name, sim, n_steps, every, on_sample, dt_estimate=None):
        if checkpoints is None:
            return sim.run(n_steps, every, on_sample, aligned_check_every(every), dt_estimate)
        if skipping and skipping[0] != name:
            return None   # done before the checkpoint
        skipping.clear()
        return checkpoints.run_batches(sim, n_steps, every, on_sample, samples,
                                       {"phase": name}, dt_estimate=dt_estimate)
    return run


@contextmanager
def stop_on_signals(checkpoints: SceneCheckpoints | None):
    """While inside: SIGTERM and Ctrl-C (SIGINT) ask ``checkpoints`` to stop the run at its
    next phase boundary or step batch, with a checkpoint (a second Ctrl-C stops at once).
    Nothing is installed without checkpoints or outside the main thread."""
    import signal
    import threading

    if checkpoints is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}

    def ask_to_stop(signum, frame):
        checkpoints.stop_signal = signal.Signals(signum).name
        signal.signal(signal.SIGINT, signal.default_int_handler)

    try:
        for sig in saved:
            signal.signal(sig, ask_to_stop)
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def read_scene_checkpoint(path) -> dict:
    """The meta of a scene checkpoint with its rows rebuilt (``rows``: dicts of numbers and
    arrays), ``within`` (the phase under way, its ``samples`` as lists; None between phases),
    ``step`` (the simulation's step count inside a phase; None between phases) and
    ``source_path`` (``path``). Raises SceneError naming what is wrong (missing,
    truncated, corrupt, another format version, not a scene checkpoint)."""
    from tibpm.engine.checkpoint import CheckpointError, read

    try:
        meta, arrays = read(path)
    except CheckpointError as exc:
        raise SceneError(str(exc)) from None
    step = None
    if "sample" in meta:   # a Simulation's checkpoint: a scene's has its meta as the extra
        step = int(meta["step"])
        meta = {**meta.get("extra", {}), "format_version": meta["format_version"]}
    if meta.get("kind") != "scene":
        raise SceneError(f"checkpoint {str(path)!r} is a Simulation's (Simulation.load), not "
                         "a scene run's")
    rows = [dict(r) for r in meta["rows"]]
    within = meta.get("within")
    samples = {}
    for key, value in arrays.items():
        if not key.startswith("extra/"):
            continue
        name = key[len("extra/"):]
        if within is not None and name.startswith("within.") and name[7:] in within["samples"]:
            samples[name[7:]] = list(value)
            continue
        parts = name.split(".", 2)
        if (len(parts) != 3 or parts[0] != "row" or not parts[1].isdigit()
                or int(parts[1]) >= len(rows)):
            raise SceneError(f"checkpoint {str(path)!r}: array {key} belongs to no row")
        rows[int(parts[1])][parts[2]] = value
    if within is not None:
        if set(samples) != set(within["samples"]):
            raise SceneError(f"checkpoint {str(path)!r}: the series "
                             f"{sorted(set(within['samples']) - set(samples))} are missing")
        within["samples"] = samples
    meta.update(rows=rows, within=within, source_path=str(path), step=step)
    return meta
