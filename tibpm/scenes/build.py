"""Pieces every scene runner shares: packing → bonded system, law, time step, progress."""

from __future__ import annotations

import sys
import time
import tomllib

import numpy as np

from tibpm.sample.packing import cubic_lattice, fcc_lattice, random_packing
from tibpm.scenes.schema import SCENE_DIR, VOLUMETRIC_LAW_META_KEYS, Scene, SceneError, Spec
from tibpm.sample.system import BondedSystem, build_system


#: the [run] keys of an oscillation fitted over whole periods with a quasi-static mass scaling
#: (scene periodic_cell; the plate scenes declare the same keys)
OSCILLATION_RUN_SCHEMA = {
    "periods": Spec("float", "simulated periods per run", gt=0),
    "skip_periods": Spec("float", "start-up periods left out of the fit", ge=0),
    "samples_per_period": Spec("int", "stress samples per period", ge=8),
    "quasi_static_ratio": Spec("float", "target ω₁/ω of the mass scaling", gt=1),
    "max_steps_per_period": Spec("int", "upper bound on steps per period", ge=16),
}


def packaged_defaults(name: str) -> dict:
    """The packaged scene file ``tibpm/scenes/NAME.toml`` as a dict (the runner's defaults)."""
    with open(SCENE_DIR / f"{name}.toml", "rb") as fh:
        data = tomllib.load(fh)
    data.pop("scene", None)
    data.pop("description", None)
    return data


def check_packing(scene: Scene, periodic=(False, False, False)):
    """Cross-key checks of [packing] and [bonds] that need more than one key."""
    pk = scene["packing"]
    kind = pk["kind"]
    need = {"cubic": ("cells", "radius"), "fcc": ("cells", "radius"),
            "random": ("box", "radius", "solid_fraction")}[kind]
    for key in need:
        if key not in pk:
            raise SceneError(f"packing.{key}: required for packing.kind = {kind!r}")
    if scene["bonds"].get("radius_mode") == "fraction" and "radius_fraction" not in scene["bonds"]:
        raise SceneError("bonds.radius_fraction: required for bonds.radius_mode = 'fraction'")


def check_time(scene: Scene):
    """A safety factor above 1 puts Δt above the stable estimate: warn before the run."""
    sf = scene["time"]["safety_factor"]
    if sf > 1.0:
        scene.warnings.append(
            f"time.safety_factor = {sf:g} > 1: the time step is above the stable estimate and "
            "the run will most likely go unstable; use a value ≤ 1 (default 0.7)")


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


def make_packing(scene: Scene, periodic=(False, False, False)):
    """(positions (N, 3) m, radii (N,) m, box (2, 3) m) of the scene's [packing]."""
    pk = scene["packing"]
    if pk["kind"] == "cubic":
        return cubic_lattice(pk["cells"], pk["radius"])
    if pk["kind"] == "fcc":
        return fcc_lattice(pk["cells"], pk["radius"])
    return random_packing(pk["box"], pk["solid_fraction"], pk["radius"],
                          pk.get("radius_std", 0.0), pk.get("seed", 0), periodic)


def make_system(scene: Scene, position, radius, box, group=None,
                periodic=(False, False, False)) -> BondedSystem:
    b = scene["bonds"]
    system = build_system(position, radius, scene["material"]["density"], b["lambda"], box,
                          periodic, group, b.get("radius_mode", "area_matched"),
                          b.get("radius_fraction", 1.0))
    if system.n_bonds == 0:
        raise SceneError(f"bonds.lambda = {b['lambda']}: the packing has no bond at this λ")
    return system


def make_law(scene: Scene):
    """The scene's bond law; with ``law.moduli = "material"`` its values are the material's,
    divided by ``law.factor`` of the scene's packing (default the bulk factor:
    :func:`tibpm.scenes.transfer.calibration_factor`)."""
    from tibpm.laws import make_law as _make_law

    return _make_law(scene.law_name, bond_law_params(scene),
                     scene["law"].get("integrator", "auto"))


def bond_law_params(scene: Scene) -> dict:
    """The bond law's parameters (Pa, Pa·s) of the scene (see :func:`make_law`)."""
    law = scene["law"]
    if law.get("moduli", "bond") != "material":
        return scene.law_params
    if "file" in law:
        raise SceneError(f"law.moduli = 'material' with law.file = {law['file']!r}: a "
                         "parameter file holds bond-law parameters (its meta.beta_kind says "
                         "how they were made); give the material moduli in [law] instead")
    from tibpm.scenes.transfer import bond_params, calibration_factor

    factor, _ = calibration_factor(law.get("factor", "bulk"), scene)
    return bond_params(scene.law_name, scene.law_params, factor)


def bond_flags(scene: Scene) -> dict:
    b = scene["bonds"]
    return {"alpha": b.get("alpha", 1.0), "tangential": b.get("tangential", True),
            "moments": b.get("moments", False)}


def scene_terms(scene: Scene, mass_scale: float = 1.0) -> list:
    """The force terms (besides bonds and prescribed groups) the scene lists: gravity when
    [gravity] gives ``g`` (its real weight under mass scaling ``mass_scale``), and the
    process terms (contacts, walls, breakage, damping: :func:`tibpm.scenes.term_sections.process_terms`)."""
    from tibpm.engine.terms import Gravity
    from tibpm.scenes.term_sections import process_terms

    g = scene.sections.get("gravity", {}).get("g")
    return ([Gravity(g, mass_scale)] if g is not None else []) + process_terms(scene.sections)


def force_terms(scene: Scene, prescribed_groups=(), periodic=(False, False, False),
                mass_scale: float = 1.0) -> list[str]:
    """The force terms a scene compiles and runs, for ``tibpm scene describe``: the words of
    :meth:`tibpm.engine.Simulation.force_terms` for the objects the run builds."""
    from tibpm.engine.catalog import compiled_terms

    f = bond_flags(scene)
    return compiled_terms(make_law(scene), f["alpha"], f["tangential"], f["moments"],
                          prescribed_groups, scene_terms(scene, mass_scale), periodic)


def refuse_gravity(scene: Scene, why: str):
    """Stop a runner that cannot take gravity, naming the section."""
    from tibpm.scenes.term_sections import given_process_sections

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
        if scene.sections.get("volumetric_law"):
            raise SceneError(f"[volumetric_law] {scene['volumetric_law']}: needs a "
                             "[volumetric] section (kind = 'nodal')")
        return None, {}
    from tibpm.engine import NodalVolume, Volumetric

    kind, weights = vol.get("kind", "nodal"), vol.get("weights", "lps")
    with_law = bulk_law_term(scene, kind)
    if with_law is not None:
        return with_law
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
    from tibpm.engine import NodalVolumeLaw
    from tibpm.laws import make_law as _make_law

    law = _make_law(vlaw["name"], {k: v for k, v in vlaw.items()
                                   if k not in VOLUMETRIC_LAW_META_KEYS},
                    vlaw.get("integrator", "auto"))
    try:
        term = NodalVolumeLaw(law)
    except ValueError as exc:
        raise SceneError(f"[volumetric_law] {exc}") from None
    return term, {"volumetric_kind": f"nodal, bulk law {law.name}",
                  "volumetric_bulk_modulus": term.bulk_modulus}


class Progress:
    """One line per stage with elapsed time and an estimate of what is left (to stderr)."""

    def __init__(self, total_work: float, enabled: bool = True, stream=None):
        self.total = float(total_work)
        self.done = 0.0
        self.start = time.perf_counter()
        self.enabled = enabled
        self.stream = stream or sys.stderr

    def advance(self, work: float, message: str):
        self.done += work
        elapsed = time.perf_counter() - self.start
        left = elapsed * (self.total - self.done) / self.done if self.done > 0 else float("nan")
        if self.enabled:
            print(f"[{self.done / self.total * 100:5.1f} %] {message}  elapsed {elapsed:6.1f} s,"
                  f" about {max(left, 0):6.1f} s left", file=self.stream, flush=True)

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.start


