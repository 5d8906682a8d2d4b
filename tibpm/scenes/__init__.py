"""Scene runners. Each module declares RUN_SCHEMA (its [run] keys), DEFAULTS (its packaged
scene file), ``check(scene)``, ``force_terms(scene)`` and ``run(scene, out_dir, progress)``."""

from tibpm.scenes import (extrusion, free_vibration, gravity_flow, oscillatory_shear, periodic_cell,
               size_convergence)

RUNNERS = {m.NAME: m for m in (free_vibration, oscillatory_shear, periodic_cell,
                                size_convergence, extrusion, gravity_flow)}
