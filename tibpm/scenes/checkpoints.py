"""Scene checkpoints: ``tibpm scene run … --checkpoint-every INTERVAL`` writes
``OUT/NAME.checkpoint.npz`` at the end of a phase of the run (the β run, each frequency) once
the interval has passed since the last one, and ``tibpm scene resume OUT/NAME.checkpoint.npz``
goes on from there to the record an uninterrupted run writes.

INTERVAL: ``10min`` or ``2h`` (wall time), ``500`` (time steps), ``0.5s`` (simulated seconds).
A checkpoint is the engine's format (:mod:`tibpm.engine.checkpoint`: ``meta`` with the format
version, tibpm and Taichi versions) holding the scene's TOML, its name, the phase reached (the
β run's result, the frequencies done) and the rows gathered so far (their arrays as
``extra/row.N.KEY``). It is removed when the complete record is written.
"""

from __future__ import annotations

import json
import re
import time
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


@dataclass
class SceneCheckpoints:
    """The checkpoints of one scene run: ``phase_done`` after each phase writes one when the
    interval has passed; ``resumed`` is the state a resumed run starts from (None: from zero)."""

    path: Path
    every: Interval | None
    scene: object
    resumed: dict | None = None
    _since: dict = field(default_factory=lambda: {"wall_s": time.perf_counter(), "steps": 0,
                                                   "sim_s": 0.0})

    def phase_done(self, phase: dict, rows: list, steps: int = 0, sim_time: float = 0.0):
        """After a phase: ``phase`` (JSON-able: what is done), ``rows`` (dicts of numbers and
        arrays), the phase's steps and simulated time (s). Writes a checkpoint when due."""
        since = self._since
        since["steps"] += int(steps)
        since["sim_s"] += float(sim_time)
        if self.every is None:
            return
        done = {"wall_s": time.perf_counter() - since["wall_s"], "steps": since["steps"],
                "sim_s": since["sim_s"]}[self.every.unit]
        if done >= self.every.amount:
            self.write(phase, rows)
            self._since = {"wall_s": time.perf_counter(), "steps": 0, "sim_s": 0.0}

    def write(self, phase: dict, rows: list) -> Path:
        from tibpm.engine.checkpoint import FORMAT, FORMAT_VERSION, write_atomically
        from tibpm.runtime import taichi_info

        import tibpm

        scalars, arrays = [], {}
        for n, row in enumerate(rows):
            kept = {}
            for key, value in row.items():
                if isinstance(value, np.ndarray):
                    arrays[f"extra/row.{n}.{key}"] = value
                else:
                    kept[key] = value.item() if isinstance(value, np.generic) else value
            scalars.append(kept)
        meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "kind": "scene",
                "tibpm_version": tibpm.__version__,
                "taichi_version": taichi_info().get("taichi_version", ""),
                "runner": self.scene.runner, "scene_name": self.scene.name,
                "scene_toml": self.scene.to_toml(), "phase": phase, "rows": scalars}
        return write_atomically(self.path, {"meta": np.array(json.dumps(meta)), **arrays})

    def finished(self):
        """The complete record is written: the checkpoint is of no more use."""
        self.path.unlink(missing_ok=True)


def read_scene_checkpoint(path) -> dict:
    """The meta of a scene checkpoint with its rows rebuilt (``rows``: dicts of numbers and
    arrays). Raises SceneError naming what is wrong (missing, truncated, corrupt, another
    format version, not a scene checkpoint)."""
    from tibpm.engine.checkpoint import CheckpointError, read

    try:
        meta, arrays = read(path)
    except CheckpointError as exc:
        raise SceneError(str(exc)) from None
    if meta.get("kind") != "scene":
        raise SceneError(f"checkpoint {str(path)!r} is a Simulation's (Simulation.load), not "
                         "a scene run's")
    rows = [dict(r) for r in meta["rows"]]
    for key, value in arrays.items():
        parts = key.split(".", 2)
        if (len(parts) != 3 or parts[0] != "extra/row" or not parts[1].isdigit()
                or int(parts[1]) >= len(rows)):
            raise SceneError(f"checkpoint {str(path)!r}: array {key} belongs to no row")
        rows[int(parts[1])][parts[2]] = value
    meta["rows"] = rows
    return meta
