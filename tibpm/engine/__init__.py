"""The simulation engine: fields, kernels and step paths of a bonded particle sample.
See README.md in this folder for the map (which file owns what, how a step runs, how to add a
force term or a law)."""

import warnings as _warnings

# the bond kinematics and the laws' channel updates are plain Python run at compile time inside
# the kernels, on purpose; Taichi warns about every such call
_warnings.filterwarnings(
    "ignore", category=SyntaxWarning,
    message=r'.*Calling non-taichi function "([\w.]+\.)?(lv|held|dot|cross|axpy|scale|sub|reject|'
            r'minimum_image|inverse_length|pack|lane|lane_vec|forces|vector_channel|'
            r'stress_readout|assemble|vector|advance|stress_of|turned_frame|image|wrap_axes)"')

from tibpm.engine.diagnostics import InstabilityError  # noqa: E402
from tibpm.engine.cell import DeformingCell
from tibpm.engine.motion import GroupMotion, Motion
from tibpm.engine.simulation import Simulation
from tibpm.engine.space import Space
from tibpm.engine.contact_law import ContactMaterial, RollingResistance
from tibpm.engine.terms import (TERMS, BondBreakage, BondRenewal, Contacts, ForceTerm, Gravity, LocalDamping, NodalVolume,
                    NodalVolumeLaw, Volumetric, Wall, Walls)
from tibpm.engine.tuning import Tuning

__all__ = ["Simulation", "Space", "DeformingCell", "Motion", "GroupMotion", "InstabilityError", "Tuning",
           "ForceTerm", "Gravity", "TERMS", "Contacts", "ContactMaterial", "RollingResistance",
           "Wall", "Walls", "LocalDamping",
           "BondBreakage", "BondRenewal", "Volumetric", "NodalVolume", "NodalVolumeLaw"]
