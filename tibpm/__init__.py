"""tibpm: a Taichi-based viscoelastic bonded particle model for computational rheology.

The package is importable without Taichi being started: Taichi is initialised only by
:func:`tibpm.runtime.init_taichi`, which scene runners and the CLI call.
"""

__version__ = "0.1.0"
