"""What a scene is, with no scene runner imported: the value spec of one key (:class:`Spec`),
the error, the validated :class:`Scene`, and the schema every scene shares: the common
sections (:data:`COMMON_SCHEMA`, the process sections among them), the [[wall]] tables
(:data:`LIST_SCHEMA`) and the [run] keys of the oscillating runners
(:data:`OSCILLATION_RUN_SCHEMA`, :data:`PLATE_RUN_SCHEMA`). Each runner adds its own [run]
keys (its ``RUN_SCHEMA``); the loader (:mod:`tibpm.scenes.loader`) checks a scene against them.

Every key's meaning, unit and bounds are its :class:`Spec` below. The process sections
(``[contact_material]``, ``[contacts]``, ``[rolling]``, ``[[wall]]``, ``[breakage]``,
``[damping]``, ``[renewal]``) are each optional: one left out, or without its switching key
(``contacts.model``, ``rolling.friction``, any of ``breakage.strain``, ``tensile``, ``shear``,
``damping.local``, ``renewal.stretch``; a wall is its table), adds nothing. The walls take the contact ``model`` and
``tangential`` of ``[contacts]`` (Hertz with friction when not given); a mesh's ``stl`` file is
found relative to the scene file's folder, else the working directory. The sections for a user:
docs/scenes.md ("Contacts, walls, breakage, damping").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from tibpm.io.toml_text import dumps
from tibpm.laws.base import INTEGRATORS
from tibpm.laws.params import plain

SCENE_DIR = Path(__file__).parent


class SceneError(ValueError):
    """A scene file or override that cannot be run; the message names the key and value."""


# ----------------------------------------------------------------------------- value specs
@dataclass
class Spec:
    """What one key accepts. kind: float, int, bool, str, floats, ints; plus bounds."""

    kind: str
    doc: str = ""
    unit: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()
    length: int | None = None
    optional: bool = False
    finite: bool = True

    def check(self, key: str, value):
        def bad(why):
            return SceneError(f"{key} = {plain(value)!r}: {why}")

        if self.kind in ("floats", "ints"):
            if not isinstance(value, list):
                value = [value] if self.length is None else value
            if not isinstance(value, list):
                raise bad(f"expected a list of {self.length or 'some'} numbers")
            if self.length is not None and len(value) != self.length:
                raise bad(f"expected a list of {self.length} numbers")
            if not value:
                raise bad("expected a non-empty list")
            scalar = Spec("float" if self.kind == "floats" else "int", gt=self.gt, ge=self.ge,
                          lt=self.lt, le=self.le, finite=self.finite)
            return [scalar.check(f"{key}[{n}]", v) for n, v in enumerate(value)]
        if self.kind == "bool":
            if not isinstance(value, bool):
                raise bad("expected true or false")
            return value
        if self.kind == "str":
            if not isinstance(value, str):
                raise bad("expected a string")
            if self.choices and value not in self.choices:
                raise bad("expected one of " + ", ".join(map(repr, self.choices)))
            return value
        if self.kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise bad("expected an integer")
        elif self.kind == "float":
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise bad("expected a number")
            value = float(value)
            if math.isnan(value) or (self.finite and math.isinf(value)):
                raise bad("expected a finite number")
        for bound, op, text in ((self.gt, lambda a, b: a > b, ">"),
                                (self.ge, lambda a, b: a >= b, "≥"),
                                (self.lt, lambda a, b: a < b, "<"),
                                (self.le, lambda a, b: a <= b, "≤")):
            if bound is not None and not op(value, bound):
                raise bad(f"expected a value {text} {bound:g}" + (f" {self.unit}" if self.unit else ""))
        return value


@dataclass
class Scene:
    """A validated scene: runner name, sections as plain dicts, and where it came from.

    name: the scene's own name, which names its record (the stem of the scene file that was
    run; the runner's name when the scene has no file). warnings: doubts found while
    validating (``tibpm scene describe`` and ``run`` print them); notes: what costs time
    but not accuracy (printed as notes, not under ``--quiet``).
    """

    runner: str
    description: str
    sections: dict
    source: str
    law_name: str = ""
    law_params: dict = field(default_factory=dict)
    name: str = ""
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    #: the ``[meta] covariance`` of law.file (tibpm calibrate), None without one: the cup
    #: scenes record the band of their exact prediction from it
    law_covariance: dict | None = None

    def __post_init__(self):
        if not self.name:
            stem = Path(self.source).stem if self.source.endswith(".toml") else ""
            self.name = stem or self.runner

    def __getitem__(self, section):
        return self.sections[section]

    def to_toml(self) -> str:
        """The full parsed scene as TOML text (for records and ``scene describe``); ``tomllib``
        reads it back to the same scene."""
        sections = dict(self.sections)
        law = sections.get("law", {})
        if "file" in law and self.law_name:  # the file's parameters written out: self-contained
            sections["law"] = {**{k: v for k, v in law.items() if k != "file"},
                               "name": self.law_name, **self.law_params}
        return dumps({"scene": self.runner, "description": self.description, **sections})


# ----------------------------------------------------------------------------- the shared schema
#: the contact constants of [contact_material] and of each [[wall]] table
MATERIAL_KEYS = {
    "E": Spec("float", "Young's modulus", "Pa", gt=0),
    "nu": Spec("float", "Poisson ratio", gt=-1, lt=0.5),
    "restitution": Spec("float", "coefficient of restitution", gt=0, le=1),
    "friction": Spec("float", "Coulomb friction coefficient", ge=0),
    "k_n": Spec("float", "normal stiffness of the linear model", "N/m", ge=0),
    "k_t": Spec("float", "tangential stiffness of the linear model", "N/m", ge=0),
}

#: the process sections: contacts, rolling resistance, breakage, local damping
PROCESS_SCHEMA: dict[str, dict[str, Spec]] = {
    "contact_material": dict(MATERIAL_KEYS),
    "contacts": {
        "model": Spec("str", "contact law of unbonded particle pairs; absent: no contacts",
                      choices=("hertz", "linear")),
        "tangential": Spec("bool", "tangential force with Coulomb friction (else normal only)"),
        "skin": Spec("float", "Verlet skin of the neighbour list (default 0.2 r_max)", "m",
                     gt=0),
        "max_partners": Spec("int", "neighbour slots per particle", ge=1),
        "exclude_bonded": Spec("bool", "bonded pairs feel no contact (until their bond breaks)"),
        "max_overlap": Spec("float", "overlap / radius at which the contact sets the stable Δt",
                            gt=0, lt=1),
        "reach": Spec("float", "pairs touch at reach × (r_i + r_j) (1: the surfaces; < 1: a "
                               "core)", gt=0, le=1),
    },
    "rolling": {
        "friction": Spec("float", "rolling friction μ_r; absent: no rolling resistance", gt=0),
        "stiffness": Spec("float", "rolling stiffness (0: 2.25 μ_r² S_n)", "N/m", ge=0),
        "damping": Spec("float", "rolling damping ratio ζ_r", ge=0),
    },
    "breakage": {
        "strain": Spec("float", "normal strain at which a bond breaks", gt=0),
        "tensile": Spec("float", "tensile strength σ = F_n/A + |M_b| R_b/I", "Pa", gt=0),
        "shear": Spec("float", "shear strength τ = |F_t|/A + |M_t| R_b/J", "Pa", gt=0),
    },
    "damping": {
        "local": Spec("float", "local non-viscous damping coefficient (settling only)", gt=0,
                      lt=1),
    },
    "kernel_stress": {  # tibpm/scenes/kernel_material.py; scenes squeeze_flow, gravity_flow
        "support": Spec("float", "kernel support radius over the particle spacing (default 2)",
                        gt=1.0),
        "number_density": Spec("bool", "the pressure also sees the particles' number density: "
                                       "K min(ln J, ln(S⁰/S)), S the kernel sum of the present "
                                       "neighbours (default false: K ln J alone)"),
        "density_memory": Spec("bool", "with number_density: J itself set to the bound "
                                       "(default true); false: the bound in the pressure only, "
                                       "J the rate's"),
        "bulk_modulus": Spec("float", "bulk modulus K of the material", "Pa", gt=0),
        "poisson_ratio": Spec("float", "Poisson ratio at the law's |G*| of the scene's time "
                                       "scale (K from it)", gt=-1.0, lt=0.5),
        "moment_floor": Spec("float", "the neighbour moment's eigenvalues lifted to at least "
                                      "this fraction of the full neighbourhood's (2π/21) R³ "
                                      "before it is inverted (default 0: the plain inverse)",
                             ge=0.0, lt=1.0),
        "core": Spec("float", "repulsive core between the particles below this fraction of "
                              "the particle spacing (default 0: none)", ge=0.0, lt=1.0),
        "core_stiffness": Spec("float", "the core's stiffness over K Δx (default 0.5: its "
                                        "step limit the K-alone one)", gt=0.0),
    },
    "renewal": {  # tibpm/engine/terms/renewal.py; scene squeeze_flow only
        "stretch": Spec("float", "tensile strain at which a bond breaks and its pair may "
                                 "re-form stress-free; absent: no renewal", gt=0),
        "compression": Spec("float", "compressive strain at which a bond breaks (default: "
                                     "stretch)", gt=0),
        "turn": Spec("float", "angle from its axis at formation at which a bond breaks "
                              "(absent: no turn limit)", "rad", gt=0, le=math.pi),
        "every": Spec("int", "steps between renewals (default: the flowing volume term's "
                             "rebuild interval, else 20)", ge=1),
        "lambda": Spec("float", "bonding distance factor of new bonds, |d| < λ (r_i + r_j) "
                                "(default: bonds.lambda)", ge=1.0),
        "capacity": Spec("float", "bond slots over the starting bond count (spare slots "
                                  "for new bonds)", ge=1.0),
        "break_beyond_reach": Spec("bool", "bonds also break once their pair is farther apart "
                                           "than the bonding distance of new bonds"),
    },
}

#: sections that are lists of tables ([[wall]]), each table checked against its schema
LIST_SCHEMA: dict[str, dict[str, Spec]] = {
    "wall": {
        "kind": Spec("str", "wall shape", choices=("plane", "cylinder_inside",
                                                   "cylinder_outside", "disc", "rectangle",
                                                   "mesh")),
        "point": Spec("floats", "a point of the wall (plane), its centre or axis point", "m",
                      length=3),
        "normal": Spec("floats", "normal (plane, disc, rectangle) or axis (cylinder)",
                       length=3),
        "radius": Spec("float", "cylinder or disc radius", "m", gt=0),
        "size": Spec("floats", "rectangle side lengths along edge and normal × edge", "m",
                     gt=0, length=2),
        "edge": Spec("floats", "rectangle's first side direction", length=3),
        "stl": Spec("str", "STL file of a mesh wall"),
        "scale": Spec("float", "the STL file's length unit", "m", gt=0),
        "offset": Spec("floats", "added to the STL vertices (after scale)", "m", length=3),
        **MATERIAL_KEYS,
        "velocity": Spec("floats", "wall velocity", "m/s", length=3),
        "amplitude": Spec("floats", "sine displacement amplitude", "m", length=3),
        "omega": Spec("float", "sine angular frequency", "rad/s", ge=0),
        "phase": Spec("float", "sine phase", "rad"),
    },
}
#: the keys of a [[wall]] table that give its shape and its motion
WALL_GEOMETRY = ("point", "normal", "radius", "size", "edge")
WALL_MOTION = ("velocity", "amplitude", "omega", "phase")

#: the sections every runner takes (its [run] keys are its own RUN_SCHEMA)
COMMON_SCHEMA: dict[str, dict[str, Spec]] = {
    "packing": {
        "kind": Spec("str", "lattice or random packing", choices=("cubic", "fcc", "random")),
        "cells": Spec("ints", "particles (cubic) or unit cells (fcc) along x, y, z", ge=1,
                      length=3),
        "radius": Spec("float", "particle radius (number mean, for random packings; with a "
                                  "size table set from it)", "m", gt=0),
        "radius_std": Spec("float", "standard deviation of the radius (random packing)", "m",
                           ge=0),
        "radius_distribution": Spec("str", "the radii's distribution (random packing; "
                                           "tibpm.sample.size_distributions)",
                                    choices=("normal", "lognormal", "uniform", "table")),
        "radius_classes": Spec("floats", "a size table's radius classes (radius_distribution "
                                         "= 'table')", "m", gt=0),
        "class_fractions": Spec("floats", "a size table's fraction of each radius class, by "
                                          "fraction_basis", ge=0),
        "fraction_basis": Spec("str", "what a size table's fractions count (volume: a sieve "
                                      "or laser-diffraction table; number: particle counts)",
                               choices=("volume", "number")),
        "box": Spec("floats", "box size of a random packing", "m", gt=0, length=3),
        "solid_fraction": Spec("float", "target solid fraction (random packing)", gt=0,
                               lt=0.74),
        "seed": Spec("int", "random seed", ge=0),
    },
    "material": {
        "density": Spec("float", "particle density", "kg/m³", gt=0),
    },
    "bonds": {
        "lambda": Spec("float", "increased-radii factor λ of the bond rule", ge=1.0),
        "radius_mode": Spec("str", "bond radius rule", choices=("area_matched", "fraction")),
        "radius_fraction": Spec("float", "bond radius / smaller particle radius", gt=0, le=1),
        "alpha": Spec("float", "tangential factor α on every k and μ", gt=0),
        "tangential": Spec("bool", "shear force in the bonds"),
        "moments": Spec("bool", "bending and twisting moments in the bonds"),
    },
    "law": {  # the meta keys; each law's parameter keys come from its schema (tibpm.laws)
        "name": Spec("str", "bond law (a name registered in tibpm.laws)"),
        "file": Spec("str", "TOML parameter file with law and [params] (overrides the keys here)"),
        "integrator": Spec("str", "law update", choices=("auto",) + INTEGRATORS),
        "moduli": Spec("str", "the law's values are the bond law's (bond) or the material's "
                              "(material: divided by law.factor)", choices=("bond", "material")),
        "factor": Spec("str", "micro-macro factor for moduli = material: bulk (the packing's "
                              "own, default) or slab (its rheometer slab β)",
                       choices=("bulk", "slab", "none")),
        "temperature": Spec("str", "the scene's temperature, unit stated ('150 C' or "
                                   "'423.15 K'): law.file's law shifted by its master curve's "
                                   "a_T (and b_T), within the fitted range"),
    },
    "time": {
        "safety_factor": Spec("float", "Δt = safety_factor × critical estimate", gt=0),
    },
    "gravity": {
        "g": Spec("floats", "gravitational acceleration; absent: no gravity", "m/s²",
                  length=3),
    },
    "volumetric": {  # absent: no volumetric term; tibpm/scenes/build.py::volumetric_term
        "kind": Spec("str", "nodal (the tetrahedra's node volumes) or bonds (LPS dilatation)",
                     choices=("nodal", "bonds")),
        "poisson_ratio": Spec("float", "target Poisson ratio; K follows from the packing",
                              ge=0, lt=0.5),
        "bulk_modulus": Spec("float", "the term's bulk modulus K", "Pa", ge=0),
        "weights": Spec("str", "kind = bonds: the dilatation's weights",
                        choices=("lps", "exact")),
    },
    "volumetric_law": {  # the meta keys; the law's parameter keys come from its schema
        "name": Spec("str", "bulk law of the nodal volumetric term (a law registered in "
                            "tibpm.laws; its moduli are bulk moduli in Pa); absent: elastic K"),
        "integrator": Spec("str", "the bulk law's update", choices=("auto",) + INTEGRATORS),
    },
    **PROCESS_SCHEMA,
}
#: the keys of [law] and of [volumetric_law] that are not their law's parameters
LAW_META_KEYS = ("name", "file", "integrator", "moduli", "factor", "temperature")
VOLUMETRIC_LAW_META_KEYS = ("name", "integrator")
#: sections whose other keys are a law's parameters (checked by the law's own schema)
LAW_SECTIONS = {"law": LAW_META_KEYS, "volumetric_law": VOLUMETRIC_LAW_META_KEYS}

#: the [run] keys of an oscillation fitted over whole periods with a quasi-static mass
#: scaling (scenes periodic_cell, oscillatory_shear, size_convergence)
OSCILLATION_RUN_SCHEMA = {
    "periods": Spec("float", "simulated periods at each frequency", gt=0),
    "skip_periods": Spec("float", "start-up periods left out of the fit", ge=0),
    "samples_per_period": Spec("int", "stress samples per period", ge=8),
    "quasi_static_ratio": Spec("float", "target ω₁/ω of the mass scaling", gt=1),
    "max_steps_per_period": Spec("int", "upper bound on steps per period", ge=16),
}
#: the [run] keys of the plate scenes (oscillatory_shear, size_convergence): the oscillation's
#: and the inertia correction of the slab
PLATE_RUN_SCHEMA = {
    **OSCILLATION_RUN_SCHEMA,
    "inertia_correction": Spec("bool", "add back the sample's leading-order inertia "
                                       "ω² Σ m u² H/A (u: the static plate mode per unit plate "
                                       "displacement) to the storage modulus"),
}
