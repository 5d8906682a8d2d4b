"""Force terms (see :mod:`tibpm.engine.terms.base` for the interface). A new term is a new
file here plus a line in :data:`TERMS`."""

from tibpm.engine.terms.base import ForceTerm
from tibpm.engine.terms.breakage import BondBreakage
from tibpm.engine.terms.contacts import Contacts
from tibpm.engine.terms.damping import LocalDamping
from tibpm.engine.terms.flowing_volume import FlowingNodalVolume
from tibpm.engine.terms.gravity import Gravity
from tibpm.engine.terms.kernel_stress import KernelStress
from tibpm.engine.terms.nodal_volume import NodalVolume
from tibpm.engine.terms.nodal_volume_law import NodalVolumeLaw
from tibpm.engine.terms.renewal import BondRenewal
from tibpm.engine.terms.volumetric import Volumetric
from tibpm.engine.terms.walls import Wall, Walls

#: the terms a scene can list by name
TERMS = {"gravity": Gravity, "contacts": Contacts, "walls": Walls,
         "local_damping": LocalDamping, "bond_breakage": BondBreakage, "volumetric": Volumetric,
         "nodal_volume": NodalVolume, "nodal_volume_law": NodalVolumeLaw,
         "flowing_nodal_volume": FlowingNodalVolume, "bond_renewal": BondRenewal,
         "kernel_stress": KernelStress}

__all__ = ["BondBreakage", "BondRenewal", "Contacts", "FlowingNodalVolume", "ForceTerm", "Gravity", "KernelStress", "LocalDamping", "NodalVolume", "NodalVolumeLaw", "TERMS", "Volumetric", "Wall", "Walls"]
