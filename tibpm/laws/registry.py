"""The registry of bond laws: name -> law class (no Taichi).

Scene files, parameter files, ``tibpm.analysis`` and ``tibpm calibrate`` find a law here by its
name; nothing outside :mod:`tibpm.laws` dispatches on a law name.
"""

from __future__ import annotations

import importlib
from typing import Any, Mapping

from tibpm.laws.base import BondLaw

#: The laws tibpm ships, "module:Class" in tibpm.laws: one line per law.
BUILTIN_LAWS = (
    "maxwell:ElasticLaw",
    "maxwell:MaxwellLaw",
    "burgers:BurgersLaw",
    "kelvin_voigt:KelvinVoigtLaw",
)

LAWS: dict[str, type[BondLaw]] = {}


def register_law(cls: type[BondLaw], *, replace: bool = False) -> type[BondLaw]:
    """Add a :class:`BondLaw` subclass to the registry under ``cls.name`` and return it (so it
    serves as a class decorator). A second law of the same name is refused unless ``replace``."""
    if not (isinstance(cls, type) and issubclass(cls, BondLaw)):
        raise TypeError(f"register_law({cls!r}): expected a subclass of tibpm.laws.BondLaw")
    name = getattr(cls, "name", "?")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"register_law({cls.__name__}): name = {name!r} must be an identifier")
    if not cls.parameters:
        raise ValueError(f"register_law({cls.__name__}): the law declares no parameters")
    if name in LAWS and LAWS[name] is not cls and not replace:
        raise ValueError(f"register_law({cls.__name__}): law {name!r} is already registered "
                         f"({LAWS[name].__module__}.{LAWS[name].__name__}); pass replace=True")
    LAWS[name] = cls
    return cls


def law_class(name: str) -> type[BondLaw]:
    """The law class registered as ``name``; ValueError naming it and the known laws if none."""
    if not isinstance(name, str) or name not in LAWS:
        raise ValueError(f"unknown law {name!r}; known laws: {', '.join(LAWS)}")
    return LAWS[name]


def law_names() -> tuple[str, ...]:
    """The registered law names, in registration order."""
    return tuple(LAWS)


def make_law(name: str, params: Mapping[str, Any], integrator: str = "auto") -> BondLaw:
    """The law ``name`` with material parameters ``params`` (validated; errors name the key)."""
    return law_class(name)(params, integrator)


def check_params(law: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Validate the parameters of the law named ``law``; a normalised copy (see
    :meth:`BondLaw.check_params`)."""
    return law_class(law).check_params(params)


for _entry in BUILTIN_LAWS:
    _module, _cls = _entry.split(":")
    register_law(getattr(importlib.import_module(f"{__package__}.{_module}"), _cls))
