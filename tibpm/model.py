"""The engine's public names, at their older home (:mod:`tibpm.engine` is the engine)."""

from .engine import GroupMotion, InstabilityError, Motion, Simulation, Tuning  # noqa: F401
