"""Force terms (see :mod:`tibpm.engine.terms.base` for the interface). A new term is a new
file here plus a line in :data:`TERMS`."""

from .base import ForceTerm
from .breakage import BondBreakage
from .contacts import Contacts
from .damping import LocalDamping
from .gravity import Gravity
from .nodal_volume import NodalVolume
from .nodal_volume_law import NodalVolumeLaw
from .prescribed import PrescribedMotion
from .volumetric import Volumetric
from .walls import Wall, Walls

#: the terms a scene can list by name
TERMS = {"gravity": Gravity, "contacts": Contacts, "walls": Walls,
         "local_damping": LocalDamping, "bond_breakage": BondBreakage, "volumetric": Volumetric,
         "nodal_volume": NodalVolume, "nodal_volume_law": NodalVolumeLaw}

__all__ = ["BondBreakage", "Contacts", "ForceTerm", "Gravity", "LocalDamping", "NodalVolume", "NodalVolumeLaw", "PrescribedMotion", "TERMS", "Volumetric", "Wall", "Walls"]
