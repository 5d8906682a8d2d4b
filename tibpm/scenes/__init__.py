"""Scene runners: one module per ``scene =`` value, each declaring itself in its ``RUNNER``
(a :class:`~tibpm.scenes.runner.SceneRunner`). :data:`RUNNERS`: runner name → SceneRunner."""

from tibpm.scenes import (extrusion, free_vibration, gravity_flow, oscillatory_shear, periodic_cell,
                          size_convergence, squeeze_flow)
from tibpm.scenes.runner import SceneRunner

RUNNERS: dict[str, SceneRunner] = {
    m.RUNNER.name: m.RUNNER for m in (free_vibration, oscillatory_shear, periodic_cell,
                                      size_convergence, extrusion, gravity_flow, squeeze_flow)}
