"""What a scene runner declares: :class:`SceneRunner`, one instance per runner module (its
``RUNNER``), gathered by name in :data:`tibpm.scenes.RUNNERS`.

The loader reads a runner's schema, defaults and check; the command line its force terms and
``run``; a study (:mod:`tibpm.study`) the optional hooks, which let a sweep share one setup
between tasks, start its dearest tasks first and measure apart from the record.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from tibpm.scenes.schema import Scene, Spec

#: the keyword arguments a runner's ``run`` may accept beside ``progress``
RUN_KEYWORDS = {
    "echo": "where status lines go (a print-like callable; None: nowhere)",
    "shared": "the result of ``shared_setup(scene)``, not computed again",
    "measured": "the result of ``measure(scene, cache)``, only recorded",
    "cache": "a dict kept between runs in one process (built kernels)",
    "checkpoints": "a SceneCheckpoints (tibpm.scenes.checkpoints): checkpoints, and the "
                   "state a resumed run goes on from",
}


@dataclass(frozen=True, eq=False)
class SceneRunner:
    """One scene runner.

    Required: ``name`` (the ``scene =`` value of its files), ``run_schema`` (its ``[run]`` keys:
    key → :class:`~tibpm.scenes.schema.Spec`), ``defaults`` (its packaged scene file as a dict),
    ``check(scene)`` (raises SceneError on values the schema cannot refuse alone),
    ``describe_terms(scene)`` (one line per force term it will run) and ``run(scene, out_dir,
    progress=True, **hooks)`` (writes the record, returns its path).

    Optional: ``run_keywords``, the keys of :data:`RUN_KEYWORDS` its ``run`` accepts;
    ``shared_setup(scene)``, a JSON-able dict the runs of scenes equal up to the dotted keys
    ``shared_across`` have in common (given back to ``run`` as ``shared``); ``task_cost(scene)``,
    an estimate (any unit, one for all scenes of the runner) by which a sweep orders its tasks;
    ``measure(scene, cache)``, everything the record is made of that needs no shared setup
    (given back to ``run`` as ``measured``).
    """

    name: str
    run_schema: dict[str, Spec]
    defaults: dict
    check: Callable[[Scene], None]
    describe_terms: Callable[[Scene], list[str]]
    run: Callable[..., Path]
    run_keywords: frozenset[str] = frozenset()
    shared_across: tuple[str, ...] = ()
    shared_setup: Callable[[Scene], dict] | None = None
    task_cost: Callable[[Scene], float] | None = None
    measure: Callable[[Scene, dict | None], Any] | None = None

    def __post_init__(self):
        object.__setattr__(self, "run_keywords", frozenset(self.run_keywords))
        unknown = self.run_keywords - set(RUN_KEYWORDS)
        if unknown:
            raise ValueError(f"runner {self.name}: run keywords {sorted(unknown)} are not "
                             f"among {sorted(RUN_KEYWORDS)}")
        for hook, fn, keyword in (("shared_setup", self.shared_setup, "shared"),
                                  ("measure", self.measure, "measured")):
            if fn is not None and keyword not in self.run_keywords:
                raise ValueError(f"runner {self.name}: {hook} given, but run does not take "
                                 f"{keyword}=")
        if self.shared_across and self.shared_setup is None:
            raise ValueError(f"runner {self.name}: shared_across without shared_setup")
