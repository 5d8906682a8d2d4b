"""Scene keys of the process terms (issue 14): particle contacts, walls, rolling resistance,
bond breakage and local damping; their schema (checked, like every key, before Taichi starts)
and the terms they make (:func:`process_terms`).

Sections (each optional; a section left out, or without its switching key, adds nothing):

- ``[contact_material]``: the particles' contact constants ``E`` (Pa), ``nu``,
  ``restitution``, ``friction``, ``k_n``, ``k_t`` (N/m, the linear model's), used by
  ``[contacts]`` and by every ``[[wall]]``;
- ``[contacts]``: ``model`` ("hertz" or "linear") switches particle–particle contact on;
  ``tangential``, ``skin`` (m), ``max_partners``, ``exclude_bonded``, ``max_overlap``; the
  walls take the same ``model`` and ``tangential`` (Hertz with friction when not given);
- ``[rolling]``: ``friction`` μ_r switches rolling resistance on (particle and wall
  contacts); ``stiffness`` (N/m, 0: 2.25 μ_r² S_n), ``damping`` ζ_r;
- ``[[wall]]`` (one table per wall): ``kind`` (plane, cylinder_inside, cylinder_outside, disc,
  rectangle, mesh), ``point``, ``normal``, ``radius``, ``size``, ``edge``; a mesh's ``stl``
  file (relative to the scene file's folder, else the working directory), ``scale`` (the
  file's unit in m) and ``offset`` (m); the wall's own ``E``, ``nu``, ``restitution``,
  ``friction``, ``k_n``, ``k_t``; its motion ``velocity`` (m/s), ``amplitude`` (m),
  ``omega`` (rad/s), ``phase`` (rad);
- ``[breakage]``: any of ``strain``, ``tensile`` (Pa), ``shear`` (Pa) switches bond breakage on;
- ``[damping]``: ``local`` (the PFC/Yade coefficient) switches local damping on.
"""

from __future__ import annotations

from pathlib import Path

from tibpm.scenes.schema import SceneError, Spec

MATERIAL_KEYS = {
    "E": Spec("float", "Young's modulus", "Pa", gt=0),
    "nu": Spec("float", "Poisson ratio", gt=-1, lt=0.5),
    "restitution": Spec("float", "coefficient of restitution", gt=0, le=1),
    "friction": Spec("float", "Coulomb friction coefficient", ge=0),
    "k_n": Spec("float", "normal stiffness of the linear model", "N/m", ge=0),
    "k_t": Spec("float", "tangential stiffness of the linear model", "N/m", ge=0),
}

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
WALL_GEOMETRY = ("point", "normal", "radius", "size", "edge")
WALL_MOTION = ("velocity", "amplitude", "omega", "phase")


def check_list_section(name: str, value, source: str, base: Path) -> list[dict]:
    """A [[name]] section: a list of tables, each key checked; the keys a wall kind needs and
    a mesh's file are checked here too, naming the table (``wall[2].radius``)."""
    schema = LIST_SCHEMA[name]
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise SceneError(f"{name} = {value!r}: expected [[{name}]] tables")
    out = []
    for n, table in enumerate(value):
        checked = {}
        for key, v in table.items():
            if key not in schema:
                raise SceneError(f"unknown key {name}[{n}].{key} = {v!r} in {source}; "
                                 f"[[{name}]] takes: " + ", ".join(schema))
            checked[key] = schema[key].check(f"{name}[{n}].{key}", v)
        if name == "wall":
            checked = _check_wall(n, checked, base)
        out.append(checked)
    return out


def _check_wall(n: int, wall: dict, base: Path) -> dict:
    kind = wall.get("kind")
    if kind is None:
        raise SceneError(f"wall[{n}].kind: missing (expected one of "
                         + ", ".join(LIST_SCHEMA["wall"]["kind"].choices) + ")")
    needs = {"cylinder_inside": ("radius",), "cylinder_outside": ("radius",),
             "disc": ("radius",), "rectangle": ("size",), "mesh": ("stl",)}.get(kind, ())
    for key in needs:
        if key not in wall:
            raise SceneError(f"wall[{n}].{key}: missing, a {kind} wall needs it")
    if kind == "mesh":
        path = Path(wall["stl"])
        if not path.is_absolute():
            path = base / path if (base / path).exists() or not path.exists() else path
        if not path.is_file():
            raise SceneError(f"wall[{n}].stl = {wall['stl']!r}: no such file")
        wall["stl"] = str(path.resolve())
    elif "stl" in wall:
        raise SceneError(f"wall[{n}].stl = {wall['stl']!r}: only a mesh wall reads a file")
    try:  # the geometry's own checks (a zero normal, an edge along the normal)
        _wall(wall, None)
    except ValueError as exc:
        raise SceneError(f"wall[{n}]: {exc}") from None
    return wall


def _material(keys: dict, base=None):
    from tibpm.engine.contact_law import ContactMaterial

    given = {k: keys[k] for k in MATERIAL_KEYS if k in keys}
    if base is None:
        return ContactMaterial(**given)
    from dataclasses import replace

    return replace(base, **given)


def _wall(table: dict, particle_material):
    """The :class:`~tibpm.engine.Wall` of one checked [[wall]] table (its material: the
    table's keys over the defaults; the mesh read only when ``particle_material`` is given,
    i.e. when building, not when checking)."""
    from tibpm.engine.motion import Motion
    from tibpm.engine.terms import Wall

    geometry = {k: tuple(table[k]) if isinstance(table[k], list) else table[k]
                for k in WALL_GEOMETRY if k in table}
    motion_keys = {k: tuple(table[k]) if isinstance(table[k], list) else table[k]
                   for k in WALL_MOTION if k in table}
    motion = Motion(**motion_keys) if motion_keys else None
    material = _material(table)
    if table["kind"] == "mesh":
        if particle_material is None:
            return None
        return Wall.from_stl(table["stl"], scale=table.get("scale", 1.0),
                             offset=tuple(table.get("offset", (0.0, 0.0, 0.0))),
                             material=material, motion=motion,
                             **{k: v for k, v in geometry.items() if k == "point"})
    return Wall(table["kind"], material=material, motion=motion, **geometry)


def process_terms(sections: dict) -> list:
    """The force terms of the process sections of a validated scene (in the order breakage,
    contacts, walls, damping), empty when none is switched on."""
    from tibpm.engine.contact_law import RollingResistance
    from tibpm.engine.terms import BondBreakage, Contacts, LocalDamping, Walls

    terms = []
    breakage = sections.get("breakage", {})
    if breakage:
        terms.append(BondBreakage(**breakage))
    material = _material(sections.get("contact_material", {}))
    rolling_keys = sections.get("rolling", {})
    if rolling_keys and "friction" not in rolling_keys:
        raise SceneError(f"[rolling] {rolling_keys!r}: give rolling.friction to switch rolling "
                         "resistance on")
    rolling = RollingResistance(**rolling_keys) if rolling_keys else None
    contacts = sections.get("contacts", {})
    model, tangential = contacts.get("model", "hertz"), contacts.get("tangential", True)
    if "model" in contacts:
        options = {k: v for k, v in contacts.items() if k not in ("model", "tangential")}
        try:
            terms.append(Contacts(material, model=model, tangential=tangential,
                                  rolling=rolling, **options))
        except ValueError as exc:
            raise SceneError(f"[contacts]: {exc}") from None
    elif set(contacts) - {"tangential"}:
        raise SceneError(f"[contacts] {contacts!r}: give contacts.model to switch particle "
                         "contacts on")
    walls = sections.get("wall", [])
    if walls:
        try:
            terms.append(Walls([_wall(w, material) for w in walls], material, model=model,
                               tangential=tangential, rolling=rolling,
                               **({"max_overlap": contacts["max_overlap"]}
                                  if "max_overlap" in contacts else {})))
        except ValueError as exc:
            raise SceneError(f"[[wall]]: {exc}") from None
    local = sections.get("damping", {}).get("local")
    if local is not None:
        terms.append(LocalDamping(local))
    return terms


def given_process_sections(sections: dict) -> list[str]:
    """The names of the process sections a scene switches on (for runners that refuse them)."""
    on = {"contacts": "model", "rolling": "friction", "damping": "local"}
    names = [name for name, key in on.items() if key in sections.get(name, {})]
    if sections.get("breakage"):
        names.append("breakage")
    if sections.get("wall"):
        names.append("wall")
    return names
