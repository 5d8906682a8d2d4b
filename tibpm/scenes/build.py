"""A validated scene turned into what the engine runs: its packing and bonded system (open, the
rheometer slab periodic in x and y, or fully periodic), its bond law (the material's moduli
divided by the packing's micro-macro factor where the scene says so), its force terms (gravity,
the process terms, the volumetric term) and the words of what it compiles; also the checks,
advice and progress lines every runner shares. Lengths in m, moduli in Pa."""

from __future__ import annotations

import dataclasses
import os
import sys
import time
import tomllib

import numpy as np

from tibpm.sample.packing import cubic_lattice, fcc_lattice, random_packing
from tibpm.sample.system import BondedSystem, build_system
from tibpm.scenes.schema import (MATERIAL_KEYS, SCENE_DIR, VOLUMETRIC_LAW_META_KEYS, WALL_GEOMETRY,
                                 WALL_MOTION, Scene, SceneError)
from tibpm.scenes.term_sections import given_process_sections

OPEN = (False, False, False)
#: the rheometer slab: periodic in x and y, its plates the bottom and top layers along z
SLAB_PERIODIC = (True, True, False)
FULLY_PERIODIC = (True, True, True)
PLATE_BOTTOM, PLATE_TOP = 1, 2
#: what ``law.factor`` may name (:func:`calibration_factor`)
FACTOR_KINDS = ("bulk", "slab", "none")


def packaged_defaults(name: str) -> dict:
    """The packaged scene file ``tibpm/scenes/NAME.toml`` as a dict (the runner's defaults)."""
    with open(SCENE_DIR / f"{name}.toml", "rb") as fh:
        data = tomllib.load(fh)
    data.pop("scene", None)
    data.pop("description", None)
    return data


def check_packing(scene: Scene, periodic=OPEN):
    """Cross-key checks of [packing] and [bonds] that need more than one key."""
    pk = scene["packing"]
    kind = pk["kind"]
    table = pk.get("radius_distribution") == "table"
    need = {"cubic": ("cells", "radius"), "fcc": ("cells", "radius"),
            "random": ("box", "solid_fraction") + (
                ("radius_classes", "class_fractions") if table else ("radius",))}[kind]
    for key in need:
        if key not in pk:
            raise SceneError(f"packing.{key}: required for packing.kind = {kind!r}")
    if scene["bonds"].get("radius_mode") == "fraction" and "radius_fraction" not in scene["bonds"]:
        raise SceneError("bonds.radius_fraction: required for bonds.radius_mode = 'fraction'")
    check_memory(scene)


SIZE_KEYS = ("radius_distribution", "radius_classes", "class_fractions", "fraction_basis")


def packing_sizes(pk: dict):
    """The radius distribution of a random [packing] (tibpm.sample.size_distributions)."""
    from tibpm.sample.size_distributions import size_distribution

    return size_distribution(pk.get("radius_distribution", "normal"), pk.get("radius"),
                             pk.get("radius_std", 0.0), pk.get("radius_classes", ()),
                             pk.get("class_fractions", ()), pk.get("fraction_basis", "volume"))


def check_sizes(pk: dict):
    """Refuse size keys a lattice does not take and a distribution that cannot be drawn; a
    size table's ``radius`` (the number-mean radius, m, which the scenes' plate layers and
    estimates use) is set from the table (a packaged scene's own radius is replaced)."""
    if pk["kind"] != "random":
        given = [k for k in SIZE_KEYS if k in pk]
        if given:
            raise SceneError(f"packing.{given[0]}: only a random packing takes it (packing.kind "
                             f"= {pk['kind']!r} has one radius, packing.radius)")
        return
    table = pk.get("radius_distribution") == "table"
    for key in ("radius_classes", "class_fractions") if table else ():
        if key not in pk:
            raise SceneError(f"packing.{key}: required for packing.radius_distribution = "
                             "'table'")
    if not table and "radius" not in pk:
        return   # a scene that sets the radius itself (size_convergence: from run.diameters)
    try:
        sizes = packing_sizes(pk)
    except ValueError as exc:
        raise SceneError(f"packing.{exc}") from None
    if not table:
        unused = [k for k in ("radius_classes", "class_fractions", "fraction_basis") if k in pk]
        if unused:
            raise SceneError(f"packing.{unused[0]}: a size table's key; set "
                             "packing.radius_distribution = 'table' to use it")
        return
    if "radius_std" in pk:
        raise SceneError("packing.radius_std: not taken with radius_distribution = 'table' "
                         "(the table gives the spread)")
    pk["radius"] = sizes.mean


#: bytes a particle and a bond take in a run (numpy build arrays, Taichi f64 fields, neighbour
#: and bond lists, the record's samples), rounded up
BYTES_PER_PARTICLE, BYTES_PER_BOND = 2048, 1024
#: bonds per particle: half the neighbours a particle bonds to in each packing
BONDS_PER_PARTICLE = {"cubic": 3, "fcc": 6, "random": 7}


def estimated_counts(packing: dict) -> tuple[float, float]:
    """(particles, bonds) the [packing] section will make, from its keys alone (no allocation)."""
    kind = packing["kind"]
    if kind in ("cubic", "fcc"):
        n = float(np.prod([float(c) for c in packing["cells"]])) * (4 if kind == "fcc" else 1)
    else:
        r = float(packing["radius"])
        n = (float(packing["solid_fraction"]) * float(np.prod(packing["box"]))
             / (4.0 / 3.0 * np.pi * r ** 3))
    return n, n * BONDS_PER_PARTICLE[kind]


def machine_memory() -> float:
    """This machine's physical memory in bytes (inf where it cannot be read)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return float("inf")


def check_memory(scene: Scene):
    """Refuse a scene whose particles and bonds need more memory than the machine has (before
    anything is allocated); warn (``scene.warnings``) above half of it."""
    n, nb = estimated_counts(scene["packing"])
    need = n * BYTES_PER_PARTICLE + nb * BYTES_PER_BOND
    have = machine_memory()
    text = (f"packing: about {n:.3g} particles and {nb:.3g} bonds need about "
            f"{need / 2**30:.3g} GiB; this machine has {have / 2**30:.3g} GiB")
    if need > have:
        raise SceneError(f"{text}: fewer packing.cells (or a larger packing.radius)")
    if need > 0.5 * have:
        scene.warnings.append(f"{text}: the run may swap or be killed")


def check_time(scene: Scene):
    """A safety factor above 1 puts Δt above the stable estimate: warn before the run."""
    sf = scene["time"]["safety_factor"]
    if sf > 1.0:
        scene.warnings.append(
            f"time.safety_factor = {sf:g} > 1: the time step is above the stable estimate and "
            "the run will most likely go unstable; use a value ≤ 1 (default 0.7)")


#: the slab's lowest network eigenfrequency over its first standing wave (π/H)·√(β_s k/ρ_eff)
#: below which the network is reported nearly floppy: the mass scaling, set by that wave, then
#: leaves network modes nearer ω than ``run.quasi_static_ratio`` asks
SOFT_MODE_RATIO = 0.5


def check_network(scene: Scene, system, prescribed_groups=(), standing_wave=None,
                  free_body: bool = False, refuse: bool = True, label: str = ""):
    """Refuse a floppy bonded network (SceneError naming what is wrong and the keys to change),
    warn about a nearly floppy one (``scene.warnings``); return its
    :class:`~tibpm.mechanics.network_checks.NetworkCheck`. standing_wave: the first standing
    wave ω₁ (rad/s) at unit law modulus the run's mass scaling assumes (a slab's), if any;
    free_body: an open sample with nothing prescribed (refused only as a random packing: a
    lattice's floppy modes are its chosen geometry's, a chain or a thin column that the cup's
    walls hold, and are warned about); refuse False: a floppy network is warned about only (a
    free body whose zero modes are no wrong answer); label: which of the scene's networks (e.g.
    one resolution), put before the message."""
    from tibpm.mechanics.network_checks import check_network as network_check

    found = network_check(system, prescribed_groups, **bond_flags(scene), free_body=free_body)
    what = f"the bonded network{f' of {label}' if label else ''}"
    lattice = free_body and scene["packing"]["kind"] != "random"
    if found.floppy and refuse and not lattice:
        raise SceneError(f"{what} is floppy: {'; '.join(found.problems())}. "
                         f"{network_advice(scene)}")
    if found.floppy:
        held = ("a lattice: what holds its floppy modes (the walls) sets the answer" if refuse
                else "its floppy modes ring at zero frequency")
        scene.warnings.append(f"{what} is floppy: {'; '.join(found.problems())}: {held}. "
                              + network_advice(scene))
        return found
    doubts = found.doubts()
    if standing_wave and found.lowest < SOFT_MODE_RATIO * standing_wave:
        q = scene["run"].get("quasi_static_ratio")
        doubts.append(f"its lowest eigenfrequency is {found.lowest / standing_wave:.3g} × the "
                      "slab's first standing wave, which the mass scaling places"
                      + (f" (network modes at {q * found.lowest / standing_wave:.3g} × ω, "
                         f"not run.quasi_static_ratio = {q:g})" if q else ""))
    if doubts:
        scene.warnings.append(f"{what} is nearly floppy: {'; '.join(doubts)}. "
                              f"{network_advice(scene)}")
    return found


def slab_network(scene: Scene) -> list:
    """The rheometer slab held by its plates, as :data:`NETWORKS_OF_RUNNER` lists it."""
    return [("", build_slab(scene)[0], (PLATE_BOTTOM, PLATE_TOP), False)]


def periodic_network(scene: Scene) -> list:
    """The fully periodic bulk of the scene's packing (one particle pinned)."""
    return [("", periodic_bulk(scene, min_cells=1), (), False)]


def open_network(scene: Scene) -> list:
    """The scene's open packing, nothing prescribed: a free body."""
    x, r, box = make_packing(scene)
    return [("", make_system(scene, x, r, box), (), True)]


def open_or_no_network(scene: Scene) -> list:
    """:func:`open_network`, or none where the kernel stress carries the material
    (run.material = 'kernel_stress': no bonds)."""
    from tibpm.scenes import kernel_material

    return [] if kernel_material.given(scene) else open_network(scene)


#: runner -> ``scene -> [(label, system, prescribed groups, free body)]``: the bonded networks
#: :func:`check_scene_networks` checks and ``tibpm scene describe`` prints (a runner whose
#: networks need its own pieces adds itself, e.g. size_convergence's resolutions)
NETWORKS_OF_RUNNER = {"oscillatory_shear": slab_network, "periodic_cell": periodic_network,
                      "free_vibration": open_network, "extrusion": open_network,
                      "gravity_flow": open_or_no_network}


def check_scene_networks(scene: Scene, refuse: bool = True):
    """:func:`check_network` on each network :data:`NETWORKS_OF_RUNNER` lists for the scene."""
    for label, system, groups, free in NETWORKS_OF_RUNNER[scene.runner](scene):
        check_network(scene, system, groups, free_body=free, refuse=refuse, label=label)


def network_summary(scene: Scene) -> str | None:
    """One line on the scene's bonded networks (:class:`~tibpm.mechanics.network_checks.
    NetworkCheck`, at unit law modulus) for ``tibpm scene describe``; None for runners
    without a checked network."""
    from tibpm.mechanics.network_checks import check_network as network_check

    networks = NETWORKS_OF_RUNNER.get(scene.runner)
    listed = networks(scene) if networks is not None else []
    if not listed:
        return None
    return "; ".join(f"{label + ': ' if label else ''}" + network_check(
        system, groups, **bond_flags(scene), free_body=free).summary()
        for label, system, groups, free in listed)


def network_advice(scene: Scene) -> str:
    """The keys that stiffen a bonded network, with their values."""
    b, pk = scene["bonds"], scene["packing"]
    text = [f"raise bonds.lambda (now {b['lambda']:g}: more bonds a particle)"]
    if pk["kind"] == "random":
        text.append(f"raise packing.solid_fraction (now {pk['solid_fraction']:g})")
    if not b.get("tangential", True):
        text.append("set bonds.tangential = true (isostatic coordination 6 → 4)")
    if not b.get("moments", False):
        text.append("set bonds.moments = true (a bond then holds a particle alone; "
                    "isostatic coordination 2)")
    return "To stiffen it: " + ", or ".join(text) + "."


def instability_message(exc: Exception, scene: Scene) -> str:
    """The instability's message with the scene's own advice (:func:`stability_advice`) in
    place of the engine's generic one."""
    generic = " Lower time.safety_factor or raise the mass scaling."
    return f"{str(exc).replace(generic, '')}\n{stability_advice(scene)}"


def explainer(scene: Scene):
    """``exc -> text``: :func:`instability_message` for this scene (for a kept record)."""
    return lambda exc: instability_message(exc, scene)


def stability_advice(scene: Scene) -> str:
    """What to change in the scene after an instability, naming the keys and their values."""
    sf = scene["time"]["safety_factor"]
    text = f"Lower time.safety_factor (now {sf:g}; at most 1, default 0.7)"
    if "quasi_static_ratio" in scene["run"]:
        return (text + f", or lower run.quasi_static_ratio (now "
                f"{scene['run']['quasi_static_ratio']:g}), which raises the mass scaling.")
    return text + f", or raise material.density (now {scene['material']['density']:g} kg/m³)."


def make_packing(scene: Scene, periodic=OPEN):
    """(positions (N, 3) m, radii (N,) m, box (2, 3) m) of the scene's [packing]."""
    pk = scene["packing"]
    if pk["kind"] == "cubic":
        return cubic_lattice(pk["cells"], pk["radius"])
    if pk["kind"] == "fcc":
        return fcc_lattice(pk["cells"], pk["radius"])
    return random_packing(pk["box"], pk["solid_fraction"], pk["radius"],
                          pk.get("radius_std", 0.0), pk.get("seed", 0), periodic,
                          sizes=packing_sizes(pk))


def make_system(scene: Scene, position, radius, box, group=None,
                periodic=OPEN) -> BondedSystem:
    b = scene["bonds"]
    system = build_system(position, radius, scene["material"]["density"], b["lambda"], box,
                          periodic, group, b.get("radius_mode", "area_matched"),
                          b.get("radius_fraction", 1.0))
    if system.n_bonds == 0:
        raise SceneError(f"bonds.lambda = {b['lambda']}: the packing has no bond at this λ")
    return system


def periodic_bulk(scene: Scene, min_cells: int = 3) -> BondedSystem:
    """The scene's packing made fully periodic, bonded: the bulk its factors come from. A
    lattice is taken at least ``min_cells`` cells a side (the periodic bond search needs 3;
    a lattice's factors do not depend on its size; 1: the cells as given)."""
    pk = scene["packing"]
    if pk["kind"] != "random" and min(pk["cells"]) < min_cells:
        pk = {**pk, "cells": [max(int(c), min_cells) for c in pk["cells"]]}
        scene = dataclasses.replace(scene, sections={**scene.sections, "packing": pk})
    x, r, box = make_packing(scene, FULLY_PERIODIC)
    return make_system(scene, x, r, box, None, FULLY_PERIODIC)


def build_slab(scene: Scene):
    """(system, H m, plate_area m²): the rheometer slab of the scene's packing, periodic in x
    and y, with plate groups PLATE_BOTTOM and PLATE_TOP (its bottom and top layers; a random
    packing's particles within a diameter of its bottom and top); H the distance between the
    plate layers' mean heights."""
    x, r, box = make_packing(scene, SLAB_PERIODIC)
    pk = scene["packing"]
    if pk["kind"] == "random":
        d = 2 * pk["radius"]
        z = x[:, 2]
        group = np.where(z < z.min() + d, PLATE_BOTTOM, np.where(z > z.max() - d, PLATE_TOP, 0))
    else:
        z = np.round((x[:, 2] - x[:, 2].min()) / (x[:, 2].max() - x[:, 2].min() + 1e-300) * 1e6)
        group = np.where(z == 0, PLATE_BOTTOM, np.where(z == z.max(), PLATE_TOP, 0))
    system = make_system(scene, x, r, box, group, SLAB_PERIODIC)
    h = x[group == PLATE_TOP, 2].mean() - x[group == PLATE_BOTTOM, 2].mean()
    size = system.box_size
    return system, float(h), float(size[0] * size[1])


# ----------------------------------------------------------------------------- the bond law
def scene_bond_law(scene: Scene):
    """The scene's bond law; with ``law.moduli = "material"`` its values are the material's,
    divided by ``law.factor`` of the scene's packing (default the bulk factor:
    :func:`calibration_factor`)."""
    from tibpm.laws import make_law

    return make_law(scene.law_name, bond_law_params(scene),
                    scene["law"].get("integrator", "auto"))


def bond_law_params(scene: Scene) -> dict:
    """The bond law's parameters (Pa, Pa·s) of the scene (see :func:`scene_bond_law`)."""
    law = scene["law"]
    if law.get("moduli", "bond") != "material":
        return scene.law_params
    if "file" in law:
        raise SceneError(f"law.moduli = 'material' with law.file = {law['file']!r}: a "
                         "parameter file holds bond-law parameters (its meta.beta_kind says "
                         "how they were made); give the material moduli in [law] instead")
    from tibpm.laws.scaling import scale_params

    factor, _ = calibration_factor(law.get("factor", "bulk"), scene)
    return scale_params(scene.law_name, scene.law_params, factor)


def calibration_factor(kind: str, scene: Scene) -> tuple[float, str]:
    """(factor, what it is) that turns the material moduli into bond moduli for the packing
    and bonds of ``scene``:

    - "bulk" (the default of ``tibpm calibrate`` and of ``law.moduli = "material"``): the
      packing made fully periodic (:func:`periodic_bulk`), its shear factor (mean of C44,
      C55, C66 per unit law modulus, static homogenisation, tibpm.mechanics.network_solver):
      the material's own, so the calibration transfers to any geometry;
    - "slab": the shear β of the rheometer slab of that packing (:func:`build_slab`; its
      plates' rotations held; the static solve the elastic β run measures within 0.1 %),
      which carries the plates' boundary layer;
    - "none": 1 (the material law taken as the bond law).
    """
    if kind not in FACTOR_KINDS:
        raise ValueError(f"factor = {kind!r}: expected one of {', '.join(FACTOR_KINDS)}")
    if kind == "none":
        return 1.0, "none: the bond law is the material law"
    flags = bond_flags(scene)
    if kind == "bulk":
        from tibpm.mechanics.network_solver import bulk_factors

        system = periodic_bulk(scene)
        value = bulk_factors(system, **flags).shear_factor
        return value, (f"bulk shear factor of scene {scene.name}'s packing made fully "
                       f"periodic ({system.n_particles} particles, α = {flags['alpha']:g})")
    from tibpm.mechanics.network_solver import slab_response

    system, h, area = build_slab(scene)
    value = float(slab_response(system, PLATE_BOTTOM, PLATE_TOP, 0, h, area,
                                **flags).modulus.real)
    return value, (f"slab shear β of scene {scene.name}'s packing between plate layers "
                   f"(rotations held; H = {h:.4g} m, α = {flags['alpha']:g})")


def bond_flags(scene: Scene) -> dict:
    b = scene["bonds"]
    return {"alpha": b.get("alpha", 1.0), "tangential": b.get("tangential", True),
            "moments": b.get("moments", False)}


def scene_terms(scene: Scene, mass_scale: float = 1.0) -> list:
    """The force terms (besides bonds and prescribed groups) the scene lists: gravity when
    [gravity] gives ``g`` (its real weight under mass scaling ``mass_scale``), and the
    process terms (contacts, walls, breakage, damping: :func:`process_terms`)."""
    from tibpm.engine.terms import Gravity

    g = scene.sections.get("gravity", {}).get("g")
    return ([Gravity(g, mass_scale)] if g is not None else []) + process_terms(scene.sections)


def process_terms(sections: dict) -> list:
    """The force terms of the process sections of a validated scene (in the order breakage,
    contacts, walls, damping), empty when none is switched on; [renewal] is the squeeze
    runner's to build (:data:`RENEWAL_RUNNERS`)."""
    from tibpm.engine.contact_law import RollingResistance
    from tibpm.engine.terms import BondBreakage, Contacts, LocalDamping, Walls

    terms = []
    breakage = sections.get("breakage", {})
    if breakage:
        terms.append(BondBreakage(**breakage))
    material = contact_material(sections.get("contact_material", {}))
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
        walls = [scene_wall(n, table) for n, table in enumerate(walls)]
        try:
            terms.append(Walls(walls, material, model=model, tangential=tangential,
                               rolling=rolling, **({"max_overlap": contacts["max_overlap"]}
                                                   if "max_overlap" in contacts else {})))
        except ValueError as exc:
            raise SceneError(f"[[wall]]: {exc}") from None
    local = sections.get("damping", {}).get("local")
    if local is not None:
        terms.append(LocalDamping(local))
    return terms


def contact_material(keys: dict):
    """The :class:`~tibpm.engine.contact_law.ContactMaterial` of the contact keys in ``keys``
    (a [contact_material] section or a [[wall]] table) over the defaults."""
    from tibpm.engine.contact_law import ContactMaterial

    return ContactMaterial(**{k: keys[k] for k in MATERIAL_KEYS if k in keys})


def scene_wall(n: int, table: dict):
    """The :class:`~tibpm.engine.Wall` of the checked [[wall]] table ``wall[n]`` (its
    material: the table's contact keys over the defaults; a mesh read from its STL file); a
    bad geometry (a zero normal, an edge along the normal) raises SceneError naming it."""
    from tibpm.engine.motion import Motion
    from tibpm.engine.terms import Wall

    def given(keys):
        return {k: tuple(table[k]) if isinstance(table[k], list) else table[k]
                for k in keys if k in table}

    geometry, motion_keys = given(WALL_GEOMETRY), given(WALL_MOTION)
    material = contact_material(table)
    try:
        motion = Motion(**motion_keys) if motion_keys else None
        if table["kind"] == "mesh":
            try:
                return Wall.from_stl(table["stl"], scale=table.get("scale", 1.0),
                                     offset=tuple(table.get("offset", (0.0, 0.0, 0.0))),
                                     material=material, motion=motion,
                                     **{k: v for k, v in geometry.items() if k == "point"})
            except Exception as exc:  # any reader's complaint about the file's contents
                raise SceneError(f"wall[{n}].stl = {str(table['stl'])!r}: not a readable STL "
                                 f"file ({exc})") from None
        return Wall(table["kind"], material=material, motion=motion, **geometry)
    except ValueError as exc:
        raise SceneError(f"wall[{n}]: {exc}") from None


def describe_terms(scene: Scene, prescribed_groups=(), periodic=OPEN,
                mass_scale: float = 1.0) -> list[str]:
    """The force terms a scene compiles and runs, for ``tibpm scene describe``: the words of
    :meth:`tibpm.engine.Simulation.describe_terms` for the objects the run builds."""
    from tibpm.engine.catalog import compiled_terms

    f = bond_flags(scene)
    return compiled_terms(scene_bond_law(scene), f["alpha"], f["tangential"], f["moments"],
                          prescribed_groups, scene_terms(scene, mass_scale), periodic)


#: the runners that build a [renewal] term (with the spare bond slots it needs)
RENEWAL_RUNNERS = ("squeeze_flow",)


def check_terms(scene: Scene):
    """Build the force terms of the scene's process sections and its bulk law (no Taichi
    fields): a missing key, a bad value, an unreadable STL file or a bulk law the term cannot
    take stops here, at load, for ``describe``, ``run`` and a sweep alike, before any work.
    A scene without process sections imports nothing of the engine here."""
    from tibpm.scenes import kernel_material

    kernel_material.check(scene)
    renewal = scene.sections.get("renewal") or {}
    if renewal and scene.runner not in RENEWAL_RUNNERS:
        raise SceneError(f"[renewal] {renewal!r}: only the {', '.join(RENEWAL_RUNNERS)} scene "
                         "takes bond renewal (it builds the spare bond slots)")
    if given_process_sections(scene.sections):
        process_terms(scene.sections)
    if scene.sections.get("volumetric_law"):
        if not scene.sections.get("volumetric"):
            raise SceneError(f"[volumetric_law] {scene['volumetric_law']}: needs a "
                             "[volumetric] section (kind = 'nodal')")
        bulk_law_term(scene, scene["volumetric"].get("kind", "nodal"))


def refuse_gravity(scene: Scene, why: str):
    """Stop a runner that cannot take gravity, naming the section."""
    if scene.sections.get("gravity", {}).get("g") is not None:
        raise SceneError(f"[gravity] g = {scene['gravity']['g']}: {why}")
    given = given_process_sections(scene.sections)
    if given:
        raise SceneError(f"[{given[0]}] {scene.sections[given[0]]!r}: this scene runs without "
                         "contacts, walls, breakage or damping")


def refuse_volumetric(scene: Scene, why: str):
    """Stop a runner that cannot take the volumetric term, naming the section."""
    for name in ("volumetric", "volumetric_law"):
        if scene.sections.get(name):
            raise SceneError(f"[{name}] {scene[name]}: {why}")


def volumetric_term(scene: Scene, system, law_modulus: float, flags: dict):
    """The scene's volumetric force term and what it was made from, or (None, {}): [volumetric]
    with ``bulk_modulus`` (Pa) as given, or ``poisson_ratio`` (K = r × ``law_modulus``, r
    from the static homogenisation of ``system`` with the term, :mod:`tibpm.analysis.
    volumetric_targets`); ``kind`` nodal (default) or bonds; with [volumetric_law] the nodal
    term's pressure follows that bulk law (:func:`bulk_law_term`; volumetric_bulk_modulus is
    then its glassy modulus)."""
    vol = scene.sections.get("volumetric", {})
    if not vol:
        return None, {}
    kind, weights = vol.get("kind", "nodal"), vol.get("weights", "lps")
    with_law = bulk_law_term(scene, kind)   # a bulk law it cannot take: before the engine
    if with_law is not None:
        return with_law
    from tibpm.engine import NodalVolume, Volumetric

    given = [k for k in ("poisson_ratio", "bulk_modulus") if k in vol]
    if len(given) != 1:
        raise SceneError(f"[volumetric] {vol}: give one of poisson_ratio or bulk_modulus")
    info = {"volumetric_kind": kind if kind == "nodal" else f"bonds ({weights} weights)"}
    if "bulk_modulus" in vol:
        k_term = float(vol["bulk_modulus"])
    else:
        from tibpm.mechanics.volumetric_targets import bulk_ratio_for_poisson

        target = bulk_ratio_for_poisson(system, vol["poisson_ratio"], flags["alpha"],
                                        flags["tangential"], flags["moments"],
                                        weights="nodal" if kind == "nodal" else weights)
        k_term = target.bulk_ratio * float(law_modulus)
        info.update(poisson_ratio_target=float(vol["poisson_ratio"]),
                    bulk_ratio=target.bulk_ratio)
    info["volumetric_bulk_modulus"] = k_term
    term = NodalVolume(k_term) if kind == "nodal" else Volumetric(k_term, weights=weights)
    return term, info


def bulk_law_term(scene: Scene, kind: str):
    """The nodal term with the scene's [volumetric_law] and what it was made from, or None
    when the scene gives no bulk law (refused with a bond-based term or with a K of its own)."""
    vlaw = scene.sections.get("volumetric_law") or {}
    if not vlaw:
        return None
    vol = scene.sections.get("volumetric", {})
    if kind != "nodal":
        raise SceneError(f"[volumetric_law] name = {vlaw['name']!r}: a bulk law needs "
                         f"volumetric.kind = 'nodal' (got {kind!r})")
    given = [k for k in ("poisson_ratio", "bulk_modulus") if k in vol]
    if given:
        raise SceneError(f"volumetric.{given[0]} = {vol[given[0]]}: the bulk law "
                         "[volumetric_law] sets the term's moduli; give one or the other")
    from tibpm.laws import make_law

    law = make_law(vlaw["name"], {k: v for k, v in vlaw.items()
                                   if k not in VOLUMETRIC_LAW_META_KEYS},
                    vlaw.get("integrator", "auto"))
    if law.free_dashpot() > 0.0:   # refused before the engine (and Taichi) is imported
        raise SceneError(f"[volumetric_law] name = {law.name!r}: a free dashpot "
                         f"({law.free_dashpot():g} Pa·s) in parallel has no stable-step "
                         "estimate in the nodal term; use a generalized Maxwell or Burgers law")
    from tibpm.engine import NodalVolumeLaw

    try:
        term = NodalVolumeLaw(law)
    except ValueError as exc:
        raise SceneError(f"[volumetric_law] {exc}") from None
    return term, {"volumetric_kind": f"nodal, bulk law {law.name}",
                  "volumetric_bulk_modulus": term.bulk_modulus}


#: the dimensions (after time) of what the force terms record; those over bonds, particles or
#: nodes are recorded once, at the last sample, the others at every sample
TERM_DIMS = {"wall_force": ("wall", "axis"), "wall_torque": ("wall", "axis"),
             "bond_broken_time": ("bond",), "bond_broken_at": ("bond", "axis"),
             "dilatation": ("particle",), "volume_ratio": ("node",), "node_pressure": ("node",)}
PER_ITEM_DIMS = ("bond", "particle", "node")


class TermRecords:
    """What a scene's own force terms record (each term's ``record(sim)``: a wall's force and
    torque, the broken-bond count, ...), sampled with the scene's samples and added to its
    record: along ``time``, or once at the last sample for values per bond, particle or node."""

    def __init__(self, terms):
        self.terms = list(terms)
        self.series: dict = {}
        self.last: dict = {}

    def sample(self, sim):
        for term in self.terms:
            for name, (values, units, long_name) in term.record(sim).items():
                dims = TERM_DIMS.get(name) or tuple(f"{name}_{k}" for k in
                                                    range(np.ndim(values)))
                if dims and dims[0] in PER_ITEM_DIMS:
                    self.last[name] = (dims, np.asarray(values), units, long_name)
                else:
                    self.series.setdefault(name, [dims, [], units, long_name])[1].append(
                        np.asarray(values))

    def add_to(self, record, samples: int):
        """Add the variables to ``record`` (a RecordBuilder), the series cut to ``samples``;
        a name the record already holds keeps the record's own."""
        for name, (dims, values, units, long_name) in self.series.items():
            if name not in record.data_vars:
                record.add(name, ("time", *dims), np.asarray(values[:samples]), units,
                           f"{long_name}, at each sample")
        for name, (dims, values, units, long_name) in self.last.items():
            if name not in record.data_vars:
                record.add(name, dims, values, units, f"{long_name}, at the last sample")
        if any("axis" in v[0] for v in (*self.series.values(), *self.last.values())) \
                and "axis" not in record.coords:
            record.add_labels("axis", ["x", "y", "z"], "axis")


class Progress:
    """One line per stage with elapsed time and an estimate of what is left (to stderr)."""

    def __init__(self, total_work: float, enabled: bool = True, stream=None):
        self.total = float(total_work)
        self.done = self._shown = 0.0
        self.start = time.perf_counter()
        self.enabled = enabled
        self.stream = stream or sys.stderr

    def advance(self, work: float, message: str):
        """Count ``work`` more done and print a line."""
        self.reach(self.done + work, message)

    def reach(self, done: float, message: str, every: float | None = None):
        """Set the work done to ``done`` and print a line; with ``every`` (a fraction of the
        total), only once that much more is done since the last line (a line within a
        stage: call it at each sample)."""
        if every is not None and done - self._shown < every * self.total:
            return
        self.done = self._shown = float(done)
        elapsed = time.perf_counter() - self.start
        left = (f"about {elapsed * max(self.total - done, 0) / done:6.1f} s left" if done > 0
                else "time left not known yet")
        if self.enabled:
            print(f"[{done / self.total * 100:5.1f} %] {message}  elapsed {elapsed:6.1f} s, "
                  f"{left}", file=self.stream, flush=True)

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.start


